#pragma once
// The terrain's colour, baked per sample when a tile goes to the GPU. The
// sun and the colour ramp do not change during a flight, so the fragment
// shader does not recompute them: each tile carries an RGBA8 texture of its
// grid samples, and a fragment is one filtered fetch at its grid
// coordinates (the texel centres are the samples).
//   rgb: the height ramp between the store's lowest and highest sample
//        (water blue at or below 0 m), lit by the sun;
//   a:   the light alone (0.3 ambient .. 1), which the level and rank
//        colours of RenderOptions are lit with.

#include <terrain/MeshBuilder.h>
#include <terrain/gl/Palette.h>

#include <cstdint>
#include <vector>

namespace terrain::gl {

// Toward the sun, from the north-west, 38 degrees up (not normalised).
inline constexpr Rgb kSun = {-0.5f, 0.6f, 0.62f};
inline constexpr Rgb kWater = {0.16f, 0.32f, 0.56f};

// The ramp's colour at t in [0, 1]: green lowlands, brown, grey rock, snow.
Rgb rampColour(float t);

// The light of a unit normal: 0.3 ambient plus 0.7 of the sun's cosine.
float sunLight(float nx, float ny, float nz);

// The samples' colours, RGBA8 with red in the low byte (GL_RGBA,
// GL_UNSIGNED_BYTE on a little-endian host): the first validX * validY
// vertices of `mesh` (its grid, row by row; the skirt takes its top's).
// minHeight and maxHeight: the store's range, which the ramp spans from
// max(minHeight, 0).
std::vector<std::uint32_t> shadeSamples(const MeshBuilder::Mesh& mesh, int validX, int validY, float minHeight,
                                        float maxHeight);

} // namespace terrain::gl
