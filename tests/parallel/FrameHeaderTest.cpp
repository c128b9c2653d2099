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
  unknownToggle[unknownToggle.size() - 2] = std::byte{32}; // the toggles, before the radix-k factor count (0)
  const auto refused = parallel::FrameHeader::parse(unknownToggle, 3);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("toggles 32"), std::string::npos) << refused.error();
  std::vector<std::byte> trailing = bytes;
  trailing.push_back(std::byte{0});
  EXPECT_FALSE(parallel::FrameHeader::parse(trailing, 3).ok());
  EXPECT_FALSE(parallel::FrameHeader::parse(bytes, 2).ok()) << "4 range bounds are 3 ranks'";
}

TEST(FrameHeader, RadixKFactorsTravelAndMustMultiplyToTheCompositingRanks) {
  // Sort-last on 6 ranks: 3x2, 2x3 and 6 travel as given.
  parallel::FrameHeader h = sortLastHeader();
  h.compositor = parallel::CompositorId::radixK;
  h.ranges = {0, 0.2, 0.4, 0.5, 0.6, 0.8, 1};
  for (const std::vector<std::int32_t>& factors : {std::vector<std::int32_t>{3, 2}, {2, 3}, {6}}) {
    h.radices = factors;
    const auto parsed = parallel::FrameHeader::parse(h.serialise(), 6);
    ASSERT_TRUE(parsed.ok()) << parsed.error();
    EXPECT_EQ(parsed->radices, factors);
  }
  // Refused: a product that is not the ranks', a factor below 2, factors on another compositor.
  auto refused = [](const parallel::FrameHeader& f, int ranks) {
    const auto parsed = parallel::FrameHeader::parse(f.serialise(), ranks);
    return parsed.ok() ? std::string() : parsed.error();
  };
  h.radices = {2, 2};
  EXPECT_NE(refused(h, 6).find("do not multiply to the 6 ranks"), std::string::npos) << refused(h, 6);
  h.radices = {1, 6};
  EXPECT_NE(refused(h, 6).find("factor 1"), std::string::npos) << refused(h, 6);
  h.radices = {3, 2};
  h.compositor = parallel::CompositorId::binarySwap;
  EXPECT_NE(refused(h, 6).find("does not composite"), std::string::npos) << refused(h, 6);
}

namespace {

// 6 ranks in 3 groups of 2: 4 strip columns, then 3 runs of 3 range bounds.
parallel::FrameHeader hybridHeader() {
  parallel::FrameHeader h = sortLastHeader();
  h.mode = parallel::Mode::Hybrid;
  h.groups = 3;
  h.splits = {0, 100, 220, 320};
  h.ranges = {0, 0.5, 1, 0, 0.25, 1, 0, 0.9, 1};
  return h;
}

std::string refusal(const parallel::FrameHeader& h, int ranks) {
  const auto parsed = parallel::FrameHeader::parse(h.serialise(), ranks);
  return parsed.ok() ? std::string() : parsed.error();
}

} // namespace

TEST(FrameHeader, HybridCarriesItsGroupsStripsAndEachGroupsRanges) {
  const parallel::FrameHeader h = hybridHeader();
  const auto parsed = parallel::FrameHeader::parse(h.serialise(), 6);
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  EXPECT_EQ(parsed->mode, parallel::Mode::Hybrid);
  EXPECT_EQ(parsed->groups, 3);
  EXPECT_EQ(parsed->splits, h.splits);
  EXPECT_EQ(parsed->ranges, h.ranges);
}

TEST(FrameHeader, HybridBoundsThatDoNotFitItsGroupsAreRefused) {
  EXPECT_NE(refusal(hybridHeader(), 5).find("divides the rank count"), std::string::npos) << "3 groups of 5 ranks";
  parallel::FrameHeader h = hybridHeader();
  h.groups = 4;
  EXPECT_NE(refusal(h, 6).find("divides the rank count"), std::string::npos);
  h = hybridHeader();
  h.groups = 0;
  EXPECT_NE(refusal(h, 6).find("divides the rank count"), std::string::npos);
  h = hybridHeader();
  h.splits = {0, 100, 320};
  EXPECT_NE(refusal(h, 6).find("strip bounds must be 4 columns"), std::string::npos);
  h = hybridHeader();
  h.ranges[5] = 0.9; // the second group's run ends below 1
  EXPECT_NE(refusal(h, 6).find("3 runs of 3 values rising from 0 to 1"), std::string::npos) << refusal(h, 6);
  h = hybridHeader();
  h.ranges[7] = 1.5; // out of order
  EXPECT_NE(refusal(h, 6).find("3 runs of 3 values"), std::string::npos);
  h = hybridHeader();
  h.ranges.pop_back();
  EXPECT_FALSE(refusal(h, 6).empty());
  // Groups belong to hybrid only.
  h = sortLastHeader();
  h.groups = 3;
  EXPECT_NE(refusal(h, 3).find("3 groups in sort-last (expected 1)"), std::string::npos) << refusal(h, 3);
}

TEST(FrameHeader, HybridSharesCoverEachStripsTilesOnceWithinItsGroup) {
  // Four tiles across a 320-wide viewport; strips [0,100) [100,220) [220,320).
  terrain::RenderingSet set;
  for (int i = 0; i < 4; ++i) {
    terrain::RenderTile t;
    t.key = terrain::TileKey{0, i, 0};
    t.rect = {i * 80, 0, i * 80 + 80, 256};
    set.tiles.push_back(t);
  }
  const parallel::FrameHeader h = hybridHeader();
  for (int g = 0; g < 3; ++g) {
    const auto tiles = parallel::groupTiles(set, h, g);
    std::size_t parts = 0;
    for (int k = 0; k < 2; ++k) {
      for (const terrain::RenderTile& t : parallel::shareOf(set, h, g * 2 + k, 1)) {
        ++parts;
        EXPECT_TRUE(std::any_of(tiles.begin(), tiles.end(), [&](const auto& s) { return s.key == t.key; }));
      }
    }
    EXPECT_EQ(parts, tiles.size()) << "group " << g; // whole tiles (1 part each), each once
  }
  EXPECT_EQ(parallel::groupTiles(set, h, 0).size(), 2u); // x 0-80 and 80-160 meet [0, 100)
  EXPECT_EQ(parallel::groupTiles(set, h, 2).size(), 2u); // 160-240 and 240-320 meet [220, 320)
  parallel::FrameHeader one = h;
  one.groups = 1;
  EXPECT_EQ(parallel::groupTiles(set, one, 0).size(), 4u) << "one group: the whole set, as sort-last";
}

TEST(FrameHeader, AHybridGroupsRadixKFactorsMultiplyToTheGroupsRanks) {
  parallel::FrameHeader h = hybridHeader(); // 6 ranks, 3 groups of 2
  h.compositor = parallel::CompositorId::radixK;
  h.radices = {2};
  EXPECT_EQ(refusal(h, 6), "");
  h.radices = {3, 2};
  EXPECT_NE(refusal(h, 6).find("do not multiply to the 2 ranks"), std::string::npos) << refusal(h, 6);
}
