#pragma once
// The codec instances, one per file; Codecs.cpp indexes them by CodecId.
// Each is stateless and may be used from any thread at once.

#include <parallel/Codec.h>

namespace parallel::codecs {

const Codec& rawCodec();
const Codec& rle64Codec();
const Codec& rleComponentCodec();
const Codec& rleSwizzleCodec();
const Codec& yuv420Codec();
const Codec& yuv420RleCodec();
const Codec& lz4Codec();
const Codec& zstdCodec();

} // namespace parallel::codecs
