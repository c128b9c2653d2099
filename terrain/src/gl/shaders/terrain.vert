#version 450 core
layout(location = 0) in vec3 aPos;
uniform mat4 uMvp;
uniform vec3 uGrid; // samples across, samples down, cells per tile side
out vec2 vTex;      // the vertex's grid coordinates (a skirt vertex: its top's) as a texel centre
out float vSkirt;
void main() {
  gl_Position = uMvp * vec4(aPos, 1.0);
  // Grid vertices come row by row, then the lowered border ring, clockwise
  // from the north-west corner: the vertex index gives the grid coordinates.
  int across = int(uGrid.x), rows = int(uGrid.y);
  int k = gl_VertexID - across * rows;
  vSkirt = k < 0 ? 0.0 : 1.0;
  vec2 grid;
  if (k < 0) {
    grid = vec2(gl_VertexID % across, gl_VertexID / across);
  } else if (k < across) {
    grid = vec2(k, 0);
  } else if (k < across + rows - 1) {
    grid = vec2(across - 1, k - across + 1);
  } else if (k < 2 * across + rows - 2) {
    grid = vec2(2 * across + rows - 3 - k, rows - 1);
  } else {
    grid = vec2(0, 2 * across + 2 * rows - 4 - k);
  }
  vTex = (grid + 0.5) / uGrid.xy;
}
