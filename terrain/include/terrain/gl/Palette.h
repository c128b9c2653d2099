#pragma once
// The colours the terrain shader tints with, here so that what explains them
// (the viewer's legend) shows the same ones: one per level of detail
// (RenderOptions::lodColours, level % 8) and one per drawing rank (tints,
// rank % 8). The renderer hands both to the shader.

#include <array>

namespace terrain::gl {

using Rgb = std::array<float, 3>;

inline constexpr std::array<Rgb, 8> kLevelColours = {{{0.90f, 0.30f, 0.30f},
                                                      {0.95f, 0.60f, 0.20f},
                                                      {0.90f, 0.90f, 0.30f},
                                                      {0.40f, 0.80f, 0.35f},
                                                      {0.30f, 0.75f, 0.85f},
                                                      {0.35f, 0.45f, 0.90f},
                                                      {0.65f, 0.40f, 0.85f},
                                                      {0.85f, 0.85f, 0.85f}}};
inline constexpr std::array<Rgb, 8> kRankColours = {{{0.95f, 0.25f, 0.25f},
                                                     {0.25f, 0.55f, 0.95f},
                                                     {0.30f, 0.85f, 0.30f},
                                                     {0.95f, 0.80f, 0.20f},
                                                     {0.75f, 0.35f, 0.90f},
                                                     {0.20f, 0.85f, 0.85f},
                                                     {0.95f, 0.55f, 0.15f},
                                                     {0.90f, 0.90f, 0.90f}}};

} // namespace terrain::gl
