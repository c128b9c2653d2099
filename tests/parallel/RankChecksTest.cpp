// Start-up checks every rank takes together: ranks that disagree on their
// configuration or their store end alike, every rank learning the first
// rank and line that differ; ranks that agree go on.

#include <parallel/InProcessCluster.h>
#include <parallel/RankChecks.h>

#include <gtest/gtest.h>

#include <functional>
#include <mutex>
#include <string>
#include <vector>

namespace {

// Every rank's outcome of ranksAgree over `text(rank)`.
std::vector<std::string> agreeOn(int ranks, const std::function<std::string(int)>& text) {
  std::vector<std::string> outcomes(static_cast<std::size_t>(ranks));
  std::mutex m;
  parallel::InProcessCluster::run(ranks, [&](parallel::Communicator& comm) {
    const auto agreed = parallel::ranksAgree(&comm, "run configuration", text(comm.rank()));
    std::lock_guard lock(m);
    outcomes[std::size_t(comm.rank())] = agreed ? "agreed" : agreed.error();
  });
  return outcomes;
}

class RankChecksAtRanks : public ::testing::TestWithParam<int> {};

TEST_P(RankChecksAtRanks, RanksThatAgreeGoOn) {
  for (const std::string& o : agreeOn(GetParam(), [](int) { return "mode = \"sort-last\"\nthreshold = 1.0\n"; })) {
    EXPECT_EQ(o, "agreed");
  }
}

TEST_P(RankChecksAtRanks, EveryRankLearnsTheFirstRankAndLineThatDiffer) {
  const int ranks = GetParam();
  const int odd = ranks - 1; // the last rank has a stale configuration
  const auto outcomes = agreeOn(ranks, [&](int rank) {
    return std::string("mode = \"sort-last\"\n") + (rank == odd ? "threshold = 2.0\n" : "threshold = 1.0\n") +
           "frames = 60\n";
  });
  for (const std::string& o : outcomes) {
    EXPECT_EQ(o, "the ranks disagree: rank " + std::to_string(odd) +
                     "'s run configuration has 'threshold = 2.0' where rank 0's has 'threshold = 1.0'");
  }
}

TEST_P(RankChecksAtRanks, ALineMissingOnOneRankIsADisagreementToo) {
  const int ranks = GetParam();
  const auto outcomes = agreeOn(ranks, [](int rank) { return rank == 1 ? "a = 1\n" : "a = 1\nb = 2\n"; });
  for (const std::string& o : outcomes) {
    EXPECT_NE(o.find("the ranks disagree: rank 1's run configuration"), std::string::npos) << o;
  }
}

INSTANTIATE_TEST_SUITE_P(SeveralRankCounts, RankChecksAtRanks, ::testing::Values(2, 3, 5));

TEST(RankChecks, OneRankAloneAlwaysAgrees) {
  EXPECT_TRUE(parallel::ranksAgree(nullptr, "store", "anything").ok());
  EXPECT_EQ(agreeOn(1, [](int) { return "x"; }).front(), "agreed");
}

} // namespace
