#pragma once
// toml++ for the project: include it through this header only. Two defects
// of toml++ 3.3.0 (Debian 12's), both found by parterra-store-fuzz:
// - It reaches __builtin_unreachable on many non-ASCII characters where it
//   looks for whitespace (U+00E9 among them): undefined behaviour. So every
//   document (keyframe files, run configurations) passes checkTomlText
//   first, which refuses such a character with its line and column.
// - It asserts, in Debug builds, on input that release builds refuse
//   cleanly (a table header "[" then a newline). Its assertions are off
//   here in every build, so Debug and sanitizer builds parse as release
//   builds do.

#include <terrain/Result.h>

#ifndef TOML_ASSERT
#define TOML_ASSERT(expr) static_assert(true)
#endif
#include <toml++/toml.h>

#include <string>
#include <string_view>

namespace terrain {

Result<void> checkTomlText(std::string_view text, const std::string& source);

} // namespace terrain
