#include <parallel/InProcessCluster.h>
#include <parallel/Trace.h>

#include <gtest/gtest.h>

#include <random>

using parallel::EventKind;
using parallel::Trace;

namespace {

Trace sample(int rank) {
  Trace t;
  t.rank = rank;
  t.frame = 41;
  t.compute("draw", 12.5);
  t.compute("readback", 1.25);
  t.send(1, 110, 4096, 0.01);
  t.receive(2, 110, 1000, 3.5);
  t.compute("composite", 2.0);
  t.flush(0.5);
  t.compute("draw", 0.5);
  return t;
}

} // namespace

TEST(Trace, SumsStagesAndBytes) {
  const Trace t = sample(0);
  EXPECT_DOUBLE_EQ(t.stageMs("draw"), 13.0);
  EXPECT_DOUBLE_EQ(t.stageMs("transmit"), 0.51);
  EXPECT_DOUBLE_EQ(t.stageMs("wait"), 3.5);
  EXPECT_EQ(t.bytesSent(), 4096);
  EXPECT_EQ(t.bytesReceived(), 1000);
  const auto totals = t.stageTotals();
  ASSERT_EQ(totals.size(), 5U);
  EXPECT_EQ(totals[0].first, "draw");
  EXPECT_EQ(totals[2].first, "transmit");
  EXPECT_EQ(t.events[2].kind, EventKind::send);
  EXPECT_EQ(t.events[2].peer, 1);
}

TEST(Trace, NeverRecordsNegativeOrNaNTimes) {
  Trace t;
  t.compute("draw", -1);
  t.compute("draw", std::nan(""));
  EXPECT_EQ(t.stageMs("draw"), 0.0);
  EXPECT_TRUE(parallel::parseTrace(parallel::toBytes(t)).ok());
}

TEST(Trace, RoundTripsAndRefusesTruncations) {
  const Trace t = sample(3);
  const auto bytes = parallel::toBytes(t);
  const auto parsed = parallel::parseTrace(bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  EXPECT_EQ(*parsed, t);
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_FALSE(parallel::parseTrace(std::span(bytes).first(n)).ok()) << n;
  }
}

TEST(Trace, SurvivesThousandsOfRandomMutations) {
  const auto original = parallel::toBytes(sample(1));
  std::mt19937_64 rng(5);
  for (int i = 0; i < 5000; ++i) {
    auto bytes = original;
    bytes[rng() % bytes.size()] = std::byte(rng() & 0xff);
    if (rng() % 3 == 0) {
      bytes.resize(rng() % bytes.size());
    }
    const auto parsed = parallel::parseTrace(bytes);
    if (parsed.ok()) {
      for (const auto& e : parsed->events) {
        EXPECT_GE(e.ms, 0.0);
        EXPECT_LE(e.stage.size(), parallel::maxStageName);
      }
    }
  }
}

TEST(Trace, RankZeroGathersEveryRanksTraceInOrder) {
  parallel::InProcessCluster::run(5, [](parallel::Communicator& comm) {
    const auto all = parallel::gatherTraces(comm, sample(comm.rank()), 0);
    ASSERT_TRUE(all.ok()) << all.error();
    if (comm.rank() != 0) {
      EXPECT_TRUE(all->empty());
      return;
    }
    ASSERT_EQ(all->size(), 5U);
    for (int r = 0; r < 5; ++r) {
      EXPECT_EQ((*all)[std::size_t(r)], sample(r));
    }
  });
}
