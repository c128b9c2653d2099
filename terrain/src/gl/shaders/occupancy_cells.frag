#version 450 core
#define CELL 8
uniform sampler2D uDepth;
uniform ivec4 uWindow; // x0, y0, x1, y1 in GL pixels (y up)
out vec4 fragColor;
void main() {
  ivec2 c = ivec2(gl_FragCoord.xy); // cell column, and row from the top
  int x0 = uWindow.x + CELL * c.x, x1 = min(x0 + CELL, uWindow.z);
  int yTop = uWindow.w - CELL * c.y, y0 = max(yTop - CELL, uWindow.y);
  float drawn = 0.0;
  if (x1 - x0 == CELL && yTop - y0 == CELL) {
    // A whole cell: a gather of 2x2 texels at each corner they share.
    vec2 size = vec2(textureSize(uDepth, 0));
    vec4 m = vec4(0.0);
    for (int j = 1; j < CELL; j += 2) {
      for (int i = 1; i < CELL; i += 2) {
        m = max(m, textureGather(uDepth, vec2(x0 + i, y0 + j) / size));
      }
    }
    drawn = max(max(m.x, m.y), max(m.z, m.w)) > 0.0 ? 1.0 : 0.0;
  } else {
    for (int y = y0; y < yTop; ++y) {
      for (int x = x0; x < x1; ++x) {
        drawn = max(drawn, texelFetch(uDepth, ivec2(x, y), 0).r > 0.0 ? 1.0 : 0.0);
      }
    }
  }
  fragColor = vec4(drawn, 0.0, 0.0, 1.0);
}
