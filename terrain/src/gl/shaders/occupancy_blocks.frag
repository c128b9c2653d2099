#version 450 core
uniform sampler2D uCellMask;
uniform ivec3 uCells; // cell columns, cell rows, cells per block side
uniform int uRows;    // block rows
out vec4 fragColor;
void main() {
  ivec2 b = ivec2(gl_FragCoord.xy);
  int cx0 = b.x * uCells.z, cy0 = (uRows - 1 - b.y) * uCells.z;
  int cx1 = min(cx0 + uCells.z, uCells.x), cy1 = min(cy0 + uCells.z, uCells.y);
  float drawn = 0.0;
  for (int y = cy0; y < cy1; ++y) {
    for (int x = cx0; x < cx1; ++x) {
      drawn = max(drawn, texelFetch(uCellMask, ivec2(x, y), 0).r);
    }
  }
  fragColor = vec4(drawn, 0.0, 0.0, 1.0);
}
