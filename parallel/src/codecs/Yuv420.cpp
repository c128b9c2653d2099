// yuv420 (lossy, thesis 3.4.2): Y per pixel, U and V per 2x2 block, the planes raw. The payload: Yuv420Format.h.

#include "Yuv420Format.h"

namespace parallel::codecs {

const Codec& yuv420Codec() {
  static const Yuv420Codec codec(CodecId::yuv420, "yuv420", false);
  return codec;
}

} // namespace parallel::codecs
