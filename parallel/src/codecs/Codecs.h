#pragma once
// The codec instances, one per file; Codecs.cpp indexes them by CodecId.
// Each is stateless and may be used from any thread at once.

#include <parallel/Codec.h>

#include <string_view>

namespace parallel::codecs {

const Codec& rawCodec();
const Codec& rle64Codec();
const Codec& rleComponentCodec();
const Codec& rleSwizzleCodec();
const Codec& yuv420Codec();
const Codec& yuv420RleCodec();
const Codec& lz4Codec();
const Codec& zstdCodec();

// What a codec is apart from its coding: its wire value, name and whether it
// is lossless, fixed at construction.
class NamedCodec : public Codec {
public:
  constexpr NamedCodec(CodecId id, std::string_view name, bool lossless) : id_(id), name_(name), lossless_(lossless) {}
  CodecId id() const final { return id_; }
  std::string_view name() const final { return name_; }
  bool lossless() const final { return lossless_; }

private:
  CodecId id_;
  std::string_view name_;
  bool lossless_;
};

} // namespace parallel::codecs
