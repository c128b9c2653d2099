#version 450 core
layout(std430, binding = 0) readonly buffer Vertices { uint data[]; }; // 5 words a vertex (Vertex)
in vec2 vGrid;
in float vSkirt;
uniform vec3 uGrid;
uniform float uMinH;
uniform float uMaxH;
uniform int uLevel;
uniform int uFlags; // 1: colour by level, 2: tile bounds
uniform int uTint;  // >= 0: the palette colour mixed in (the drawing rank)
uniform int uStrips[9]; // sort-first rank colours: strip k covers columns uStrips[k] .. uStrips[k + 1]
uniform int uStripCount;
uniform vec3 uSun;
out vec4 fragColor;
vec3 ramp(float t) {
  const vec3 c0 = vec3(0.18, 0.42, 0.20), c1 = vec3(0.47, 0.60, 0.30), c2 = vec3(0.62, 0.50, 0.32);
  const vec3 c3 = vec3(0.52, 0.45, 0.42), c4 = vec3(0.96, 0.96, 0.98);
  if (t < 0.25) return mix(c0, c1, t / 0.25);
  if (t < 0.5) return mix(c1, c2, (t - 0.25) / 0.25);
  if (t < 0.8) return mix(c2, c3, (t - 0.5) / 0.3);
  return mix(c3, c4, (t - 0.8) / 0.2);
}
uniform vec3 uLevels[8]; // terrain/gl/Palette.h: a colour per level of detail
uniform vec3 uRanks[8];  // and per drawing rank
vec3 normalAt(int v) {
  int p = int(data[v * 5 + 3]);
  return max(vec3(bitfieldExtract(p, 0, 10), bitfieldExtract(p, 10, 10), bitfieldExtract(p, 20, 10)) / 511.0, -1.0);
}
float heightAt(int v) { return uintBitsToFloat(data[v * 5 + 4]); }
void main() {
  int across = int(uGrid.x), rows = int(uGrid.y);
  vec2 cell = clamp(floor(vGrid), vec2(0.0), vec2(max(across - 2, 0), max(rows - 2, 0)));
  vec2 f = clamp(vGrid - cell, 0.0, 1.0);
  int a = int(cell.y) * across + int(cell.x), d = a + across + 1;
  int b = f.x >= f.y ? a + 1 : a + across; // the upper-right triangle (a, a + 1, d) or the lower-left (a, a + across, d)
  float u = f.x >= f.y ? f.x - f.y : f.y - f.x, w = min(f.x, f.y); // weights of b and d
  vec3 n = normalize((1.0 - u - w) * normalAt(a) + u * normalAt(b) + w * normalAt(d));
  float vHeight = (1.0 - u - w) * heightAt(a) + u * heightAt(b) + w * heightAt(d);
  vec2 vUv = vGrid / uGrid.z;
  float light = 0.3 + 0.7 * max(dot(n, normalize(uSun)), 0.0);
  vec3 base;
  if ((uFlags & 1) != 0) {
    base = uLevels[uLevel % 8];
  } else if (vHeight <= 0.0) {
    base = vec3(0.16, 0.32, 0.56);
  } else {
    float lo = max(uMinH, 0.0);
    base = ramp(clamp((vHeight - lo) / max(uMaxH - lo, 1.0), 0.0, 1.0));
  }
  vec3 c = base * light;
  int tint = uTint;
  for (int k = 0; k < uStripCount; ++k) {
    if (gl_FragCoord.x >= float(uStrips[k]) && gl_FragCoord.x < float(uStrips[k + 1])) tint = k;
  }
  if (tint >= 0) {
    c = mix(c, uRanks[tint % 8] * light, 0.6);
  }
  if ((uFlags & 2) != 0 && vSkirt == 0.0) {
    vec2 d = min(vUv, 1.0 - vUv);
    vec2 w = fwidth(vUv) * 1.5;
    if (d.x < w.x || d.y < w.y) c = vec3(1.0, 0.15, 0.1);
  }
  fragColor = vec4(c, 1.0);
}
