#pragma once
// How a frame is split over the ranks, and its names ("single",
// "sort-first", "sort-last"), parsed once where a configuration is read.

#include <terrain/Result.h>

#include <string_view>

namespace parallel {

enum class Mode {
  Single,    // one rank draws the whole frame
  SortFirst, // each rank draws a vertical strip of the screen; the destination assembles the strips
  SortLast,  // each rank draws a range of the rendering set into a full frame; a compositor merges them by depth
};

std::string_view modeName(Mode mode);                   // "single", "sort-first", "sort-last"
terrain::Result<Mode> parseMode(std::string_view name); // refuses other names, listing the valid ones

} // namespace parallel
