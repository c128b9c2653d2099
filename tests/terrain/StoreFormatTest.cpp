#include <terrain/StoreFormat.h>

#include <gtest/gtest.h>

using namespace terrain;

namespace {

Manifest sampleManifest() {
  Manifest m;
  m.generator = "test";
  m.created = "2026-01-01T00:00:00Z";
  m.sources = {{"/data/a.tif", 123, 1201, 1201}};
  m.crsWkt = "GEOGCS[\"WGS 84\"]";
  m.geoTransform = {-124.0004, 1.0 / 1200, 0, 50.0004, 0, -1.0 / 1200};
  m.frame = FrameKind::Geographic;
  m.frameOrigin = {49.5, -123.5, 0};
  m.sampleType = SampleType::Int16;
  m.codec = Codec::Lz4;
  m.width = 1201;
  m.height = 1201;
  m.tileSize = 256;
  m.levels = 4;
  m.filledVoids = 42;
  m.levelStats = {LevelStats{0, 8, 151, 151, 1, 1, 1, 1000, -5, 2000, 300, 600}};
  return m;
}

} // namespace

TEST(StoreFormat, ManifestRoundTripsThroughJson) {
  const Manifest m = sampleManifest();
  auto back = manifestFromJson(manifestToJson(m), "m.json");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->sources[0].path, "/data/a.tif");
  EXPECT_EQ(back->geoTransform, m.geoTransform);
  EXPECT_EQ(back->frame, FrameKind::Geographic);
  EXPECT_EQ(back->codec, Codec::Lz4);
  EXPECT_EQ(back->filledVoids, 42u);
  ASSERT_EQ(back->levelStats.size(), 1u);
  EXPECT_EQ(back->levelStats[0].maxError, 300.0f);
}

TEST(StoreFormat, RejectsManifestsThatAreNotOursOrInconsistent) {
  EXPECT_FALSE(manifestFromJson("not json", "m.json").ok());
  EXPECT_FALSE(manifestFromJson("{\"format\": \"other\"}", "m.json").ok());
  Manifest m = sampleManifest();
  m.version = 99;
  auto future = manifestFromJson(manifestToJson(m), "m.json");
  ASSERT_FALSE(future.ok());
  EXPECT_NE(future.error().find("version 99"), std::string::npos) << future.error();
  m = sampleManifest();
  m.levels = 7;
  auto wrong = manifestFromJson(manifestToJson(m), "m.json");
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().find("m.json"), std::string::npos);
  m = sampleManifest();
  m.tileSize = 100;
  EXPECT_FALSE(manifestFromJson(manifestToJson(m), "m.json").ok());
}

TEST(StoreFormat, IndexRoundTripsAndDetectsDamage) {
  std::vector<TileEntry> entries(3);
  for (int i = 0; i < 3; ++i) {
    entries[i].key = {2, i, 3 - i};
    entries[i].codec = Codec::Zstd;
    entries[i].offset = 16 + 1000u * i;
    entries[i].storedBytes = 999;
    entries[i].checksum = 0xdeadbeefu + i;
    entries[i].minHeight = -1.5f * static_cast<float>(i);
    entries[i].maxHeight = 100.25f * static_cast<float>(i);
    entries[i].error = 3.5f;
    entries[i].filledVoids = 7;
  }
  std::vector<std::uint8_t> bytes;
  encodeIndex(entries, bytes);
  auto back = decodeIndex(bytes, "i");
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->size(), 3u);
  EXPECT_EQ((*back)[2].key, (TileKey{2, 2, 1}));
  EXPECT_EQ((*back)[1].checksum, 0xdeadbeefu + 1);
  EXPECT_EQ((*back)[2].maxHeight, 200.5f);

  auto flipped = bytes;
  flipped[kIndexHeaderBytes + 5] ^= 1;
  EXPECT_FALSE(decodeIndex(flipped, "i").ok());
  auto truncated = bytes;
  truncated.resize(bytes.size() - 10);
  auto t = decodeIndex(truncated, "tiles.idx");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().find("truncated"), std::string::npos) << t.error();
  auto badMagic = bytes;
  badMagic[0] = 'X';
  EXPECT_FALSE(decodeIndex(badMagic, "i").ok());
}

TEST(StoreFormat, QuadrantErrorsRoundTripAsBoundsAndVersionOneReadsThemAsTheTiles) {
  std::vector<TileEntry> entries(2);
  entries[0].key = {1, 0, 0};
  entries[0].error = 12.75f;
  entries[0].quadrantError = {quadrantErrorCode(12.75, 12.75f), quadrantErrorCode(3.1, 12.75f),
                              quadrantErrorCode(0.0, 12.75f), quadrantErrorCode(12.7, 12.75f)};
  entries[1].key = {1, 1, 0};
  std::vector<std::uint8_t> bytes;
  encodeIndex(entries, bytes);
  auto back = decodeIndex(bytes, "i");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ((*back)[0].quadrantError, entries[0].quadrantError);
  EXPECT_EQ((*back)[0].quadrantErrorMetres(0), 12.75);
  EXPECT_GE((*back)[0].quadrantErrorMetres(1), 3.1);
  EXPECT_LT((*back)[0].quadrantErrorMetres(1), 3.1 + 12.75 / 255);
  EXPECT_EQ((*back)[0].quadrantErrorMetres(2), 0.0);
  EXPECT_GE((*back)[0].quadrantErrorMetres(3), 12.7);
  // A version 1 index has no quadrant errors: each quadrant is the whole tile's.
  bytes[8] = 1;
  auto old = decodeIndex(bytes, "i");
  ASSERT_TRUE(old.ok()) << old.error();
  for (int q = 0; q < 4; ++q) {
    EXPECT_EQ((*old)[0].quadrantErrorMetres(q), 12.75);
  }
  bytes[8] = 3;
  EXPECT_FALSE(decodeIndex(bytes, "i").ok());
  // Codes that would zero a tile's error are damage, not data.
  entries[0].quadrantError = {0, 0, 0, 0};
  encodeIndex(entries, bytes);
  auto zeroed = decodeIndex(bytes, "tiles.idx");
  ASSERT_FALSE(zeroed.ok());
  EXPECT_NE(zeroed.error().find("tile 1/0/0"), std::string::npos) << zeroed.error();
  // The code never understates, whatever the float rounding.
  for (int i = 0; i <= 1000; ++i) {
    const float error = 0.1f + 0.37f * float(i);
    const double q = double(error) * (i % 97) / 96.0;
    TileEntry e;
    e.error = error;
    e.quadrantError[0] = quadrantErrorCode(q, error);
    EXPECT_GE(e.quadrantErrorMetres(0), q) << i;
    EXPECT_LE(e.quadrantErrorMetres(0), q + double(error) / 255 + 1e-9) << i;
  }
}
