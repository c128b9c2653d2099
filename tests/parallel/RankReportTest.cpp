// The report every rank sends rank 0 after a frame: every field survives the
// wire, and rank 0 refuses a report that is not one, is of another version,
// is cut short, or carries figures or tiles it cannot trust, naming the rank.

#include <parallel/render/RankReport.h>

#include <terrain/TileGrid.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace {

// A store of one 64-cell tile at level 0 and its four children.
terrain::TileTable smallTable() {
  terrain::TileGrid grid;
  grid.tileSize = 64;
  grid.width = 129;
  grid.height = 129;
  grid.levels = terrain::TileGrid::levelsFor(129, 129, 64);
  std::vector<std::vector<terrain::TileInfo>> levels(std::size_t(grid.levels));
  for (int l = 0; l < grid.levels; ++l) {
    levels[std::size_t(l)].resize(std::size_t(grid.tilesX(l)) * grid.tilesY(l));
    for (terrain::TileInfo& t : levels[std::size_t(l)]) {
      t.exists = true;
      t.triangles = 64 * 64 * 2 + 4 * 64 * 2;
    }
  }
  return terrain::TileTable(grid, std::move(levels));
}

parallel::RankReport sample() {
  parallel::RankReport r;
  r.stats.frame.frame = 3;
  r.stats.frame.rank = 2;
  r.stats.frame.drawMs = 12.5;
  r.stats.frame.triangles = 123456;
  r.stats.frame.tilesPerLevel = {1, 4};
  r.stats.frame.hits = {2, 3};
  r.stats.frame.misses = {0, 1};
  r.stats.frame.fragments = 999;
  r.stats.composite.compositor = "binary-swap";
  r.stats.composite.codec = "lz4";
  r.stats.composite.roiRegions = 3;
  r.stats.composite.tracedMs = {{"select", 1.5}, {"draw", 10.0}, {"transmit", 0.25}};
  r.stats.composite.bytesSent = 4096;
  r.stats.balance.balancer = "lod-aware";
  r.stats.balance.renderMs = 20;
  r.stats.balance.bounds = {0, 0.5, 1};
  r.sent = {8192, 4096, 0, 0};
  r.probes.push_back({parallel::CodecId::zstd, {1000, 200, 0.5, 0.25}});
  r.balance.renderMs = 20;
  r.balance.triangles = 123456;
  r.balance.resident = {5, 9, 17};
  terrain::MeshCounts::Record c;
  c.key = {1, 0, 1};
  c.triangles.fill(100);
  c.triangles[0] = 8000;
  r.meshCounts.push_back(c);
  r.fills.push_back({terrain::TileKey{1, 1, 0}.code(), 500, 1000});
  r.trace.rank = 2;
  r.trace.frame = 3;
  r.trace.compute("draw", 10.0);
  return r;
}

struct ReportParse : ::testing::Test {
  terrain::TileTable table = smallTable();
  terrain::MeshCounts counts{table.grid()};
  parallel::RankReport::Expected expected() const {
    parallel::RankReport::Expected e;
    e.rank = 2;
    e.probes = 1U << std::uint8_t(parallel::CodecId::zstd);
    e.table = &table;
    e.counts = &counts;
    e.viewportPixels = 320.0 * 256.0;
    return e;
  }
};

TEST_F(ReportParse, EveryFieldSurvivesTheWire) {
  const parallel::RankReport r = sample();
  const auto parsed = parallel::RankReport::parse(r.serialise(), expected());
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  EXPECT_EQ(parsed->stats.frame.frame, 3);
  EXPECT_EQ(parsed->stats.frame.drawMs, 12.5);
  EXPECT_EQ(parsed->stats.frame.triangles, 123456);
  EXPECT_EQ(parsed->stats.frame.tilesPerLevel, r.stats.frame.tilesPerLevel);
  EXPECT_EQ(parsed->stats.frame.misses, r.stats.frame.misses);
  EXPECT_EQ(parsed->stats.frame.fragments, 999);
  EXPECT_EQ(parsed->stats.composite.compositor, "binary-swap");
  EXPECT_EQ(parsed->stats.composite.roiRegions, 3);
  EXPECT_EQ(parsed->stats.composite.tracedMs, r.stats.composite.tracedMs);
  EXPECT_EQ(parsed->stats.balance.bounds, r.stats.balance.bounds);
  EXPECT_EQ(parsed->stats.balance.balancer, "lod-aware");
  // The same line in stats.jsonl from the parsed report as from the sent one.
  EXPECT_EQ(parallel::statsLine(parsed->stats), parallel::statsLine(r.stats));
  ASSERT_EQ(parsed->probes.size(), 1u);
  EXPECT_EQ(parsed->probes[0].codec, parallel::CodecId::zstd);
  EXPECT_EQ(parsed->probes[0].sample.codedBytes, 200);
  EXPECT_EQ(parsed->balance.resident, r.balance.resident);
  ASSERT_EQ(parsed->meshCounts.size(), 1u);
  EXPECT_EQ(parsed->meshCounts[0].key, r.meshCounts[0].key);
  EXPECT_EQ(parsed->meshCounts[0].full, table.at(r.meshCounts[0].key).triangles) << "from the table";
  ASSERT_EQ(parsed->fills.size(), 1u);
  EXPECT_EQ(parsed->fills[0].fragments, 500u);
  EXPECT_EQ(parsed->trace.stageMs("draw"), 10.0);
}

TEST_F(ReportParse, RefusesWhatIsNotAReportOrOfAnotherVersion) {
  std::vector<std::byte> bytes = sample().serialise();
  std::vector<std::byte> other = bytes;
  other[0] = std::byte{0};
  auto parsed = parallel::RankReport::parse(other, expected());
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.error().find("rank 2"), std::string::npos) << parsed.error();
  EXPECT_NE(parsed.error().find("not a rank report"), std::string::npos) << parsed.error();
  other = bytes;
  other[4] = std::byte{0x7f};
  parsed = parallel::RankReport::parse(other, expected());
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.error().find("version"), std::string::npos) << parsed.error();
}

TEST_F(ReportParse, RefusesEveryCutShortReport) {
  const std::vector<std::byte> bytes = sample().serialise();
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::vector<std::byte> cut(bytes.begin(), bytes.begin() + std::ptrdiff_t(n));
    EXPECT_FALSE(parallel::RankReport::parse(cut, expected()).ok()) << n << " of " << bytes.size() << " bytes";
  }
}

TEST_F(ReportParse, RefusesFiguresAndTilesRankZeroCannotTrust) {
  auto refused = [&](const parallel::RankReport& r, const std::string& what) {
    const auto parsed = parallel::RankReport::parse(r.serialise(), expected());
    ASSERT_FALSE(parsed.ok()) << what;
    EXPECT_NE(parsed.error().find("rank 2"), std::string::npos) << what << ": " << parsed.error();
  };
  parallel::RankReport r = sample();
  r.probes[0].codec = parallel::CodecId::lz4; // not asked for
  refused(r, "a probe of a codec the header did not ask for");
  r = sample();
  r.probes.push_back(r.probes[0]);
  refused(r, "a codec probed twice");
  r = sample();
  r.balance.drawMs = std::numeric_limits<double>::quiet_NaN();
  refused(r, "a non-finite balancing figure");
  r = sample();
  r.balance.fetchMs = -1;
  refused(r, "a negative balancing figure");
  r = sample();
  r.balance.resident = {9, 5};
  refused(r, "held tiles out of order");
  r = sample();
  r.meshCounts[0].key = {7, 0, 0}; // no level 7 in this store
  refused(r, "mesh counts of a tile not in the store");
  r = sample();
  r.meshCounts[0].triangles[1] = 9000; // more than band 0
  refused(r, "mesh counts that rise with the tolerance");
  r = sample();
  r.fills[0].pixels = 320 * 256 + 1;
  refused(r, "a fill beyond the viewport");
  r = sample();
  r.fills[0].fragments = 1u << 30;
  refused(r, "more fragments than a drawing can pass");
  r = sample();
  r.sent = {100, 0, 0, 0};
  refused(r, "messages coded into nothing");
}

} // namespace
