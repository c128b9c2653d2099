// The frame header rank 0 broadcasts: every field survives the wire, and
// rank 0's bytes are checked before a rank draws from them.

#include <parallel/render/ParallelRenderer.h>

#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

namespace {

parallel::FrameHeader sortLastHeader() {
  parallel::FrameHeader h;
  h.frame = 7;
  h.camera.position = {100, 200, 3000};
  h.camera.target = {400, 500, 0};
  h.camera.width = 320;
  h.camera.height = 256;
  h.mode = parallel::Mode::SortLast;
  h.ranges = {0, 0.25, 0.7, 1};
  h.compositor = parallel::CompositorId::binarySwap;
  h.codec = parallel::CodecId::lz4;
  h.probes = 3;
  return h;
}

} // namespace

TEST(FrameHeader, EveryToggleTravelsWithTheFrame) {
  for (unsigned bits = 0; bits < 32; ++bits) {
    parallel::FrameHeader h = sortLastHeader();
    h.toggles = parallel::DrawToggles::fromBits(std::uint8_t(bits));
    ASSERT_EQ(h.toggles.bits(), bits);
    const auto parsed = parallel::FrameHeader::parse(h.serialise(), 3);
    ASSERT_TRUE(parsed.ok()) << parsed.error();
    EXPECT_EQ(parsed->toggles, h.toggles) << bits;
    EXPECT_EQ(parsed->frame, 7);
    EXPECT_EQ(parsed->ranges, h.ranges);
    EXPECT_EQ(parsed->compositor, parallel::CompositorId::binarySwap);
    EXPECT_EQ(parsed->codec, parallel::CodecId::lz4);
    EXPECT_EQ(parsed->probes, 3);
    EXPECT_EQ(parsed->camera.position, h.camera.position);
  }
  parallel::DrawToggles t;
  t.rankColours = true;
  t.roi = true;
  EXPECT_EQ(parallel::DrawToggles::fromBits(t.bits()), t);
}

TEST(FrameHeader, TruncatedOrUnknownBytesAreRefused) {
  const std::vector<std::byte> bytes = sortLastHeader().serialise();
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::vector<std::byte> cut(bytes.begin(), bytes.begin() + std::ptrdiff_t(n));
    EXPECT_FALSE(parallel::FrameHeader::parse(cut, 3).ok()) << n << " of " << bytes.size() << " bytes";
  }
  std::vector<std::byte> unknownToggle = bytes;
  unknownToggle.back() = std::byte{32};
  const auto refused = parallel::FrameHeader::parse(unknownToggle, 3);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("toggles 32"), std::string::npos) << refused.error();
  std::vector<std::byte> trailing = bytes;
  trailing.push_back(std::byte{0});
  EXPECT_FALSE(parallel::FrameHeader::parse(trailing, 3).ok());
  EXPECT_FALSE(parallel::FrameHeader::parse(bytes, 2).ok()) << "4 range bounds are 3 ranks'";
}
