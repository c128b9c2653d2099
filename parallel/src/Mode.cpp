#include <parallel/Mode.h>

#include <array>
#include <string>

namespace parallel {

namespace {
constexpr std::array<std::string_view, 5> kModes = {"single", "sort-first", "sort-last", "hybrid", "auto"};
} // namespace

std::string_view modeName(Mode mode) {
  switch (mode) {
  case Mode::Single: return kModes[0];
  case Mode::SortFirst: return kModes[1];
  case Mode::SortLast: return kModes[2];
  case Mode::Hybrid: return kModes[3];
  case Mode::Auto: return kModes[4];
  }
  return "invalid";
}

terrain::Result<Mode> parseMode(std::string_view name) {
  for (const Mode m : {Mode::Single, Mode::SortFirst, Mode::SortLast, Mode::Hybrid, Mode::Auto}) {
    if (modeName(m) == name) {
      return m;
    }
  }
  return terrain::fail("unknown mode \"" + std::string(name) +
                       "\" (expected one of single, sort-first, sort-last, hybrid, auto)");
}

} // namespace parallel
