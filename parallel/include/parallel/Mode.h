#pragma once
// How a frame is split over the ranks, and its names ("single",
// "sort-first", "sort-last", "hybrid"), parsed once where a configuration is read.

#include <terrain/Result.h>

#include <string_view>

namespace parallel {

enum class Mode {
  Single,    // one rank draws the whole frame
  SortFirst, // each rank draws a vertical strip of the screen; the destination assembles the strips
  SortLast,  // each rank draws a range of the rendering set into a full frame; a compositor merges them by depth
  Hybrid,    // sort-first between groups of ranks, sort-last within a group (Equalizer's 2D over DB)
  Auto,      // a run's setting, never a frame's: rank 0 picks each frame's mode, groups and compositor
             // from the scaling model (FrameCoordinator)
};
// Whether the ranks read back depth and composite by it (sort-last, hybrid).
// (Auto: it may.)
inline bool composites(Mode mode) { return mode == Mode::SortLast || mode == Mode::Hybrid || mode == Mode::Auto; }
// How many frames the ranks' windows add up to: sort-last N (every rank the
// whole frame), hybrid N / groups (each group's ranks its strip), else 1.
inline double windowsPerFrame(Mode mode, int ranks, int groups) {
  return mode == Mode::SortLast ? double(ranks) : mode == Mode::Hybrid ? double(ranks) / double(groups) : 1.0;
}

std::string_view modeName(Mode mode);                   // "single", "sort-first", "sort-last", "hybrid", "auto"
terrain::Result<Mode> parseMode(std::string_view name); // refuses other names, listing the valid ones

} // namespace parallel
