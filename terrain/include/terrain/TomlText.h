#pragma once
// The check every TOML document (keyframe files, run configurations) passes
// before toml++ parses it: ASCII only. toml++ 3.3.0, Debian 12's, reaches
// __builtin_unreachable on many non-ASCII characters where it looks for
// whitespace (U+00E9 among them): undefined behaviour, found by
// parterra-store-fuzz under UBSan. So such a character is refused with its
// line and column instead of being handed to the parser.

#include <terrain/Result.h>

#include <string>
#include <string_view>

namespace terrain {

Result<void> checkTomlText(std::string_view text, const std::string& source);

} // namespace terrain
