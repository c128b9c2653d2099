// The RAM pool and its loaders, on a real store (N57E011).

#include <datatools/Tiler.h>
#include <terrain/TileCache.h>

#include "TestSupport.h"

#include <filesystem>
#include <fstream>
#include <thread>

using namespace parterra::test;
using namespace terrain;

namespace {

class TileCacheTest : public ::testing::Test {
protected:
  void SetUp() override {
    PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
    datatools::TilerOptions o;
    o.tileSize = 64; // many small tiles
    auto r = datatools::buildStore({hgt}, dir_ / "store", o, {});
    ASSERT_TRUE(r.ok()) << r.error();
    auto s = TileStore::open(dir_ / "store");
    ASSERT_TRUE(s.ok()) << s.error();
    store_ = std::make_unique<TileStore>(std::move(*s));
  }

  std::vector<FetchRequest> leaves(int count, double priority = 1.0) const {
    std::vector<FetchRequest> out;
    const int leaf = store_->grid().leafLevel();
    for (int y = 0; y < store_->grid().tilesY(leaf) && int(out.size()) < count; ++y) {
      for (int x = 0; x < store_->grid().tilesX(leaf) && int(out.size()) < count; ++x) {
        out.push_back({TileKey{leaf, x, y}, priority - 0.001 * double(out.size())});
      }
    }
    return out;
  }
  // A decoded 64-cell tile: its samples and its split errors (adaptive meshes).
  std::uint64_t oneTile() const { return 2 * std::uint64_t(65 * 65) * sizeof(float) + sizeof(Tile); }

  ScratchDir dir_;
  std::unique_ptr<TileStore> store_;
};

} // namespace

TEST_F(TileCacheTest, LoadsRequestedTilesAsynchronouslyAndServesThem) {
  TileCache cache(*store_, {});
  const int me = cache.addConsumer();
  const auto wanted = leaves(10);
  EXPECT_EQ(cache.get(wanted[0].key), nullptr); // not yet: a miss, never a wait
  cache.request(me, wanted);
  cache.waitIdle();
  for (const auto& r : wanted) {
    auto t = cache.get(r.key);
    ASSERT_NE(t, nullptr) << r.key.str();
    EXPECT_EQ(t->key, r.key);
    EXPECT_EQ(t->size, 65);
  }
  const auto s = cache.stats();
  EXPECT_EQ(s.loads, 10);
  EXPECT_EQ(s.hits[store_->grid().leafLevel()], 10);
  EXPECT_EQ(s.misses[store_->grid().leafLevel()], 1);
  EXPECT_GT(s.bytesRead, 0u);
}

TEST_F(TileCacheTest, NeverExceedsItsBudget) {
  CacheOptions o;
  o.budgetBytes = 5 * oneTile();
  TileCache cache(*store_, o);
  const int me = cache.addConsumer();
  for (int round = 0; round < 4; ++round) {
    auto wanted = leaves(40);
    std::rotate(wanted.begin(), wanted.begin() + 10 * round, wanted.end());
    cache.request(me, {wanted.begin(), wanted.begin() + 12});
    for (int i = 0; i < 50; ++i) {
      EXPECT_LE(cache.residentBytes(), o.budgetBytes);
      std::this_thread::yield();
    }
    cache.waitIdle();
    EXPECT_LE(cache.residentBytes(), o.budgetBytes);
    EXPECT_LE(cache.residentTiles(), 5u);
  }
  EXPECT_GT(cache.stats().evictions, 0);
}

TEST_F(TileCacheTest, EvictsLeastRecentlyUsedWhenOverBudget) {
  CacheOptions o;
  o.budgetBytes = 3 * oneTile();
  o.loaderThreads = 1;
  TileCache cache(*store_, o);
  const int me = cache.addConsumer();
  const auto k = leaves(4);
  for (int i = 0; i < 3; ++i) { // A, B, C in this order
    cache.request(me, {k[i]});
    cache.waitIdle();
  }
  ASSERT_NE(cache.get(k[0].key), nullptr); // A is used again: B is now the oldest
  cache.request(me, {k[3]});
  cache.waitIdle();
  EXPECT_TRUE(cache.resident(k[0].key));
  EXPECT_FALSE(cache.resident(k[1].key));
  EXPECT_TRUE(cache.resident(k[2].key));
  EXPECT_TRUE(cache.resident(k[3].key));
  EXPECT_EQ(cache.stats().evictions, 1);
}

TEST_F(TileCacheTest, LoadsEachTileOnceUnderConcurrentRequests) {
  CacheOptions o;
  o.loaderThreads = 4;
  TileCache cache(*store_, o);
  const auto wanted = leaves(30);
  std::vector<std::thread> consumers;
  consumers.reserve(6);
  for (int c = 0; c < 6; ++c) {
    consumers.emplace_back([&] {
      const int me = cache.addConsumer();
      for (int repeat = 0; repeat < 5; ++repeat) {
        cache.request(me, wanted);
        for (const auto& r : wanted) {
          (void)cache.get(r.key);
        }
      }
    });
  }
  for (auto& t : consumers) {
    t.join();
  }
  cache.waitIdle();
  EXPECT_EQ(cache.stats().loads, 30);
  EXPECT_EQ(cache.residentTiles(), 30u);
  // Everybody gets the one copy.
  EXPECT_EQ(cache.get(wanted[3].key).get(), cache.get(wanted[3].key).get());
}

TEST_F(TileCacheTest, CancelsStaleRequestsWhenTheViewMovesOn) {
  CacheOptions o;
  o.loaderThreads = 1;
  o.maxTilesPerRead = 1;    // a read per tile
  o.storage.latency = 0.02; // 20 ms per read: the queue cannot drain at once
  TileCache cache(*store_, o);
  const int me = cache.addConsumer();
  const auto first = leaves(30);
  cache.request(me, first);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  const std::vector<FetchRequest> moved{first[29], first[28]};
  cache.request(me, moved);
  cache.waitIdle();
  const auto s = cache.stats();
  EXPECT_GE(s.cancelled, 20);
  EXPECT_LE(s.loads, 30 - s.cancelled);
  EXPECT_TRUE(cache.resident(first[29].key));
  EXPECT_TRUE(cache.resident(first[28].key));
  EXPECT_FALSE(cache.resident(first[15].key));
}

TEST_F(TileCacheTest, StorageModelChargesBandwidthAndLatencyPerRead) {
  CacheOptions o;
  o.storage = StorageModel{1e6, 0.001}; // 1 MB/s, 1 ms
  o.maxTilesPerRead = 1;
  TileCache cache(*store_, o);
  const int me = cache.addConsumer();
  cache.request(me, leaves(8));
  cache.waitIdle();
  const auto s = cache.stats();
  EXPECT_EQ(s.loads, 8);
  EXPECT_EQ(s.reads, 8);
  EXPECT_NEAR(s.modelledSeconds, 8 * 0.001 + double(s.bytesRead) / 1e6, 1e-9);
}

TEST_F(TileCacheTest, OneReadBringsSiblingsStoredSideBySide) {
  // The four children of a tile lie back to back in the Z-ordered pack.
  const int leaf = store_->grid().leafLevel();
  std::vector<FetchRequest> children;
  std::uint64_t span = 0;
  for (int c = 0; c < 4; ++c) {
    const TileKey k = TileKey{leaf - 1, 1, 1}.child(c);
    children.push_back({k, 1.0 - 0.1 * c});
    const TileEntry* e = store_->find(k);
    ASSERT_NE(e, nullptr);
    if (c > 0) {
      const TileEntry* before = store_->find(TileKey{leaf - 1, 1, 1}.child(c - 1));
      ASSERT_EQ(e->offset, before->offset + before->storedBytes) << "siblings are stored side by side";
    }
    span += e->storedBytes;
  }
  CacheOptions o;
  o.loaderThreads = 1;
  o.storage = StorageModel{1e6, 0.001};
  TileCache cache(*store_, o);
  const int me = cache.addConsumer();
  cache.request(me, children);
  cache.waitIdle();
  const auto s = cache.stats();
  EXPECT_EQ(s.loads, 4);
  EXPECT_EQ(s.reads, 1);
  EXPECT_EQ(s.bytesRead, span);
  EXPECT_NEAR(s.modelledSeconds, 0.001 + double(span) / 1e6, 1e-9) << "one latency for the run";
  for (const auto& r : children) {
    const auto t = cache.get(r.key);
    ASSERT_NE(t, nullptr);
    auto direct = store_->read(r.key);
    ASSERT_TRUE(direct.ok());
    EXPECT_EQ(t->raw, direct->raw) << r.key.str();
  }
  // With one tile per read, four reads; with two, two.
  for (const int most : {1, 2}) {
    o.maxTilesPerRead = most;
    TileCache limited(*store_, o);
    limited.request(limited.addConsumer(), children);
    limited.waitIdle();
    EXPECT_EQ(limited.stats().loads, 4);
    EXPECT_EQ(limited.stats().reads, 4 / most) << most << " tiles per read at most";
  }
}

TEST_F(TileCacheTest, ATruncatedPackFailsOnlyTheTilesItCuts) {
  // The last two tiles of the pack, back to back: cut the pack inside the last one.
  const auto& all = store_->entries();
  ASSERT_GE(all.size(), 2u);
  const TileEntry before = all[all.size() - 2], last = all.back();
  ASSERT_EQ(last.offset, before.offset + before.storedBytes);
  std::filesystem::resize_file(dir_ / "store/tiles.pack", last.offset + last.storedBytes / 2);
  auto reopened = TileStore::open(dir_ / "store");
  ASSERT_TRUE(reopened.ok()) << reopened.error();
  CacheOptions o;
  o.loaderThreads = 1;
  TileCache cache(*reopened, o);
  cache.request(cache.addConsumer(), {{last.key, 1.0}, {before.key, 0.9}});
  cache.waitIdle();
  EXPECT_NE(cache.get(before.key), nullptr) << "read on its own when the run cannot be";
  EXPECT_EQ(cache.get(last.key), nullptr);
  EXPECT_EQ(cache.stats().failures, 1);
  ASSERT_EQ(cache.errors().size(), 1u);
  EXPECT_NE(cache.errors()[0].find(last.key.str()), std::string::npos) << cache.errors()[0];
}

TEST_F(TileCacheTest, ReportsTilesThatFailToLoadAndKeepsServingTheRest) {
  // Damage one leaf tile's payload.
  const auto wanted = leaves(3);
  const TileEntry* victim = store_->find(wanted[1].key);
  ASSERT_NE(victim, nullptr);
  {
    std::fstream pack(dir_ / "store/tiles.pack", std::ios::in | std::ios::out | std::ios::binary);
    pack.seekp(static_cast<std::streamoff>(victim->offset + victim->storedBytes / 2));
    const char garbage[4] = {'\x13', '\x37', '\x42', '\x00'};
    pack.write(garbage, 4);
  }
  CacheOptions o;
  o.dropPageCache = true;
  TileCache cache(*store_, o);
  const int me = cache.addConsumer();
  cache.request(me, wanted);
  cache.waitIdle();
  EXPECT_EQ(cache.stats().failures, 1);
  ASSERT_EQ(cache.errors().size(), 1u);
  EXPECT_NE(cache.errors()[0].find("tile " + wanted[1].key.str()), std::string::npos) << cache.errors()[0];
  EXPECT_NE(cache.get(wanted[0].key), nullptr);
  EXPECT_EQ(cache.get(wanted[1].key), nullptr);
  EXPECT_NE(cache.get(wanted[2].key), nullptr);
}

TEST_F(TileCacheTest, CountsHitsAndMissesPerConsumer) {
  TileCache cache(*store_, {});
  const int a = cache.addConsumer(), b = cache.addConsumer();
  const auto wanted = leaves(4);
  const int leaf = store_->grid().leafLevel();
  EXPECT_EQ(cache.get(wanted[0].key, a), nullptr); // a: one miss
  cache.request(a, wanted);
  cache.waitIdle();
  for (const auto& r : wanted) {
    EXPECT_NE(cache.get(r.key, b), nullptr); // b: four hits on what a asked for
  }
  const auto sa = cache.stats(a), sb = cache.stats(b), all = cache.stats();
  EXPECT_EQ(sa.misses[std::size_t(leaf)], 1);
  EXPECT_EQ(sa.hits[std::size_t(leaf)], 0);
  EXPECT_EQ(sb.hits[std::size_t(leaf)], 4);
  EXPECT_EQ(sb.misses[std::size_t(leaf)], 0);
  EXPECT_EQ(all.hits[std::size_t(leaf)], 4);
  EXPECT_EQ(all.misses[std::size_t(leaf)], 1);
  EXPECT_EQ(sa.loads, all.loads); // the pool's own counters are shared
}

// settle(): the loop behind every "until everything wanted has arrived".
TEST_F(TileCacheTest, SettleRepeatsUntilDoneOrUntilNothingMoreCanArrive) {
  TileCache cache(*store_, {});
  const int me = cache.addConsumer();
  const auto wanted = leaves(4);
  // Done at once: no wait.
  int calls = 0;
  Settled s = settle(cache, 10, [&] {
    ++calls;
    return SettleStep{true, false};
  });
  EXPECT_EQ(s.rounds, 0);
  EXPECT_FALSE(s.stalled);
  EXPECT_EQ(calls, 1);
  // The tiles asked for arrive in the wait after the first attempt; the second finds them all.
  s = settle(cache, 10, [&] {
    std::size_t here = 0;
    for (const auto& r : wanted) {
      here += cache.get(r.key) != nullptr ? 1 : 0;
    }
    if (here < wanted.size()) {
      cache.request(me, wanted);
    }
    return SettleStep{here == wanted.size(), false};
  });
  EXPECT_EQ(s.rounds, 1);
  EXPECT_FALSE(s.stalled);
  // Never done, nothing arriving and no progress of its own: it stops after one wait, stalled.
  s = settle(cache, 10, [] { return SettleStep{false, false}; });
  EXPECT_EQ(s.rounds, 1);
  EXPECT_TRUE(s.stalled);
  // Progress of its own keeps it going, up to the limit.
  calls = 0;
  s = settle(cache, 5, [&] {
    ++calls;
    return SettleStep{false, true};
  });
  EXPECT_EQ(s.rounds, 5);
  EXPECT_FALSE(s.stalled);
  EXPECT_EQ(calls, 5);
  // Progress that never wants less (more than fits, going round in
  // circles) stops after kSettlePatience attempts without a new least.
  calls = 0;
  s = settle(cache, 1000, [&] {
    ++calls;
    return SettleStep{false, true, 40};
  });
  EXPECT_TRUE(s.stalled);
  EXPECT_EQ(calls, 1 + kSettlePatience);
  // Wanting less each time keeps it going until done, however long.
  calls = 0;
  s = settle(cache, 1000, [&] {
    ++calls;
    return SettleStep{calls == 50, true, std::size_t(50 - calls)};
  });
  EXPECT_FALSE(s.stalled);
  EXPECT_EQ(calls, 50);
  // A pause (a rebuild round that wants as much as before) is not a stall.
  calls = 0;
  s = settle(cache, 1000, [&] {
    ++calls;
    return SettleStep{calls == 30, true, std::size_t(30 - calls / 3)};
  });
  EXPECT_FALSE(s.stalled);
  EXPECT_EQ(calls, 30);
}
