#include <terrain/TomlText.h>

#include <cstdio>

namespace terrain {

Result<void> checkTomlText(std::string_view text, const std::string& source) {
  int line = 1, column = 1;
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= 0x80) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", unsigned(byte));
      return fail(source + ":" + std::to_string(line) + ":" + std::to_string(column) + ": byte " + hex +
                  " is not ASCII (these files are ASCII: the TOML parser of this build misbehaves on some other "
                  "characters)");
    }
    if (c == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {};
}

} // namespace terrain
