#version 450 core
// The colour baked per sample at upload (terrain/gl/Shading.h): rgb the lit
// height ramp, a the light. One filtered fetch at the fragment's grid
// coordinates: an adaptive mesh's large triangles shade as the full grid's
// samples do, so simplifying moves only the geometry, within its error bound.
// TERRAIN_DECORATED (defined by the renderer for its second program): level
// and rank colours and tile bounds, which a plain frame does not pay for.
layout(binding = 0) uniform sampler2D uShade;
in vec2 vTex;
in float vSkirt;
out vec4 fragColor;
#ifdef TERRAIN_DECORATED
uniform vec3 uGrid;
uniform int uLevel;
uniform int uFlags; // 1: colour by level, 2: tile bounds
uniform int uTint;  // >= 0: the palette colour mixed in (the drawing rank)
uniform int uStrips[9]; // sort-first rank colours: strip k covers columns uStrips[k] .. uStrips[k + 1]
uniform int uStripCount;
uniform vec3 uLevels[8]; // terrain/gl/Palette.h: a colour per level of detail
uniform vec3 uRanks[8];  // and per drawing rank
void main() {
  vec4 shade = texture(uShade, vTex);
  float light = shade.a;
  vec3 c = (uFlags & 1) != 0 ? uLevels[uLevel % 8] * light : shade.rgb;
  int tint = uTint;
  for (int k = 0; k < uStripCount; ++k) {
    if (gl_FragCoord.x >= float(uStrips[k]) && gl_FragCoord.x < float(uStrips[k + 1])) tint = k;
  }
  if (tint >= 0) {
    c = mix(c, uRanks[tint % 8] * light, 0.6);
  }
  if ((uFlags & 2) != 0 && vSkirt == 0.0) {
    vec2 vUv = (vTex * uGrid.xy - 0.5) / uGrid.z;
    vec2 d = min(vUv, 1.0 - vUv);
    vec2 w = fwidth(vUv) * 1.5;
    if (d.x < w.x || d.y < w.y) c = vec3(1.0, 0.15, 0.1);
  }
  fragColor = vec4(c, 1.0);
}
#else
void main() { fragColor = vec4(texture(uShade, vTex).rgb, 1.0); }
#endif
