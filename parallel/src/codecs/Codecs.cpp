#include <parallel/Codec.h>

#include "Codecs.h"

#include <array>
#include <cassert>
#include <string>

namespace parallel {

namespace {

const std::array<const Codec*, codecCount>& registry() {
  static const std::array<const Codec*, codecCount> codecs = [] {
    const std::array<const Codec*, codecCount> all{
        &codecs::rawCodec(),    &codecs::rle64Codec(),     &codecs::rleComponentCodec(), &codecs::rleSwizzleCodec(),
        &codecs::yuv420Codec(), &codecs::yuv420RleCodec(), &codecs::lz4Codec(),          &codecs::zstdCodec(),
    };
    for (int i = 0; i < codecCount; ++i) {
      assert(static_cast<int>(all[std::size_t(i)]->id()) == i);
    }
    return all;
  }();
  return codecs;
}

} // namespace

const Codec& codecFor(CodecId id) {
  assert(static_cast<int>(id) < codecCount);
  return *registry()[static_cast<std::size_t>(id)];
}

std::vector<std::string_view> codecNames() {
  std::vector<std::string_view> names;
  names.reserve(codecCount);
  for (const Codec* codec : registry()) {
    names.push_back(codec->name());
  }
  return names;
}

terrain::Result<CodecId> codecByName(std::string_view name) {
  std::string valid;
  for (const Codec* codec : registry()) {
    if (codec->name() == name) {
      return codec->id();
    }
    valid += (valid.empty() ? "" : ", ") + std::string(codec->name());
  }
  return terrain::fail("unknown codec '" + std::string(name) + "' (valid: " + valid + ")");
}

} // namespace parallel
