// yuv420-rle: yuv420 with its Y, U and V planes run-length coded. The payload: Yuv420Format.h.

#include "Yuv420Format.h"

namespace parallel::codecs {

const Codec& yuv420RleCodec() {
  static const Yuv420Codec codec(CodecId::yuv420Rle, "yuv420-rle", true);
  return codec;
}

} // namespace parallel::codecs
