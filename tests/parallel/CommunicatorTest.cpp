#include <parallel/InProcessCluster.h>
#include <parallel/RankGroup.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <numeric>
#include <stdexcept>
#include <thread>

using parallel::ClusterAborted;
using parallel::Communicator;
using parallel::CommunicatorError;
using parallel::InProcessCluster;

namespace {

std::vector<std::byte> bytes(std::initializer_list<int> values) {
  std::vector<std::byte> out;
  for (const int v : values) {
    out.push_back(std::byte(v));
  }
  return out;
}

std::vector<std::byte> pattern(std::size_t n, int seed) {
  std::vector<std::byte> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = std::byte((i * 31 + std::size_t(seed)) & 0xff);
  }
  return out;
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

class Ranks : public ::testing::TestWithParam<int> {};

} // namespace

TEST_P(Ranks, GivesEachRankItsNumber) {
  std::atomic<int> sum{0};
  InProcessCluster::run(GetParam(), [&](Communicator& comm) {
    EXPECT_EQ(comm.size(), GetParam());
    sum += comm.rank();
  });
  EXPECT_EQ(sum, GetParam() * (GetParam() - 1) / 2);
}

TEST_P(Ranks, DeliversMessagesOfOneTagInPostingOrderAndMatchesByTag) {
  InProcessCluster::run(GetParam(), [](Communicator& comm) {
    const int n = comm.size();
    const int next = (comm.rank() + 1) % n;
    const int previous = (comm.rank() + n - 1) % n;
    comm.post(next, 7, bytes({1}));
    comm.post(next, 8, bytes({9, 9}));
    comm.post(next, 7, bytes({2}));
    comm.post(next, 7, {});
    comm.flush();
    EXPECT_EQ(comm.receive(previous, 8), bytes({9, 9})); // posted second, taken first
    EXPECT_EQ(comm.receive(previous, 7), bytes({1}));
    EXPECT_EQ(comm.receive(previous, 7), bytes({2}));
    EXPECT_TRUE(comm.receive(previous, 7).empty());
  });
}

TEST_P(Ranks, BroadcastsAnyLength) {
  InProcessCluster::run(GetParam(), [](Communicator& comm) {
    for (const std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(100003)}) {
      const int root = comm.size() - 1;
      std::vector<std::byte> data = comm.rank() == root ? pattern(n, 3) : bytes({5, 5, 5});
      comm.broadcast(data, root);
      EXPECT_EQ(data, pattern(n, 3));
    }
  });
}

TEST_P(Ranks, GathersInRankOrderOnRootOnly) {
  InProcessCluster::run(GetParam(), [](Communicator& comm) {
    const int root = comm.size() / 2;
    const auto all = comm.gather(pattern(std::size_t(comm.rank()) * 10, comm.rank()), root);
    if (comm.rank() != root) {
      EXPECT_TRUE(all.empty());
      return;
    }
    ASSERT_EQ(int(all.size()), comm.size());
    for (int r = 0; r < comm.size(); ++r) {
      EXPECT_EQ(all[std::size_t(r)], pattern(std::size_t(r) * 10, r));
    }
  });
}

TEST_P(Ranks, AllOkIsTheAndOfEveryRank) {
  InProcessCluster::run(GetParam(), [](Communicator& comm) {
    EXPECT_TRUE(comm.allOk(true));
    EXPECT_FALSE(comm.allOk(comm.rank() != comm.size() - 1));
    comm.barrier();
    EXPECT_TRUE(comm.allOk(true));
  });
}

INSTANTIATE_TEST_SUITE_P(OddProcessCounts, Ranks, ::testing::Range(1, 8));

TEST(InProcessCluster, SendsToItself) {
  InProcessCluster::run(1, [](Communicator& comm) {
    comm.post(0, 3, bytes({4}));
    EXPECT_EQ(comm.receive(0, 3), bytes({4}));
  });
}

TEST(InProcessCluster, AReceiveThatNothingMatchesTimesOutInsteadOfHanging) {
  const auto start = std::chrono::steady_clock::now();
  try {
    InProcessCluster::run(
        2, [](Communicator& comm) { (void)comm.receive(1 - comm.rank(), 5); }, std::chrono::milliseconds(100));
    FAIL() << "no timeout";
  } catch (const CommunicatorError& e) {
    EXPECT_NE(std::string(e.what()).find("tag 5"), std::string::npos) << e.what();
  }
  EXPECT_LT(secondsSince(start), 5.0);
}

TEST(InProcessCluster, AReceiveFromARankThatReturnedFailsAtOnce) {
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(InProcessCluster::run(2,
                                     [](Communicator& comm) {
                                       if (comm.rank() == 0) {
                                         (void)comm.receive(1, 1);
                                       }
                                     }),
               CommunicatorError);
  EXPECT_LT(secondsSince(start), 5.0);
}

TEST(InProcessCluster, AbortEndsEveryWaitingRank) {
  const auto start = std::chrono::steady_clock::now();
  try {
    InProcessCluster::run(4, [](Communicator& comm) {
      if (comm.rank() == 2) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        comm.abort(7);
      }
      if (comm.rank() == 3) {
        comm.barrier();
      }
      (void)comm.receive(2, 1);
    });
    FAIL() << "abort did not end the run";
  } catch (const ClusterAborted& e) {
    EXPECT_EQ(e.code(), 7);
  }
  EXPECT_LT(secondsSince(start), 5.0);
}

TEST(InProcessCluster, AnExceptionOnOneRankEndsTheRunAndIsRethrown) {
  const auto start = std::chrono::steady_clock::now();
  try {
    InProcessCluster::run(3, [](Communicator& comm) {
      if (comm.rank() == 1) {
        throw std::runtime_error("draw failed");
      }
      (void)comm.receive(1, 1);
    });
    FAIL() << "no exception";
  } catch (const ClusterAborted& e) {
    FAIL() << "rethrew a secondary failure: " << e.what();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "draw failed");
  }
  EXPECT_LT(secondsSince(start), 5.0);
}

TEST(InProcessCluster, RefusesBadPeersTagsAndRankCounts) {
  EXPECT_THROW(InProcessCluster::run(0, [](Communicator&) {}), std::invalid_argument);
  EXPECT_THROW(InProcessCluster::run(2, [](Communicator& comm) { comm.post(2, 0, {}); }), CommunicatorError);
  EXPECT_THROW(InProcessCluster::run(2, [](Communicator& comm) { comm.post(0, -1, {}); }), CommunicatorError);
  EXPECT_THROW(InProcessCluster::run(1, [](Communicator& comm) { (void)comm.receive(0, parallel::tags::maxTag + 1); }),
               CommunicatorError);
}

// Hybrid's groups: ranks {odd} and {even} of 5 (or 7) as communicators of
// their own, at the same time: their messages and collectives stay inside
// them, numbered in the order given, and a trace's peers map back.
TEST(RankGroup, TwoGroupsAtOnceKeepTheirMessagesAndCollectivesApart) {
  for (const int n : {5, 7}) {
    std::atomic<int> checked{0};
    InProcessCluster::run(n, [&](Communicator& comm) {
      std::vector<int> members;
      for (int r = comm.rank() % 2; r < n; r += 2) {
        members.push_back(r);
      }
      std::reverse(members.begin(), members.end()); // numbered from the highest parent rank
      parallel::RankGroup group(comm, members);
      EXPECT_EQ(group.size(), int(members.size()));
      EXPECT_EQ(group.parentRank(group.rank()), comm.rank());
      // A ring inside the group, by group rank.
      const int next = (group.rank() + 1) % group.size();
      const int previous = (group.rank() + group.size() - 1) % group.size();
      group.post(next, 7, bytes({comm.rank()}));
      const auto got = group.receive(previous, 7);
      EXPECT_EQ(got, bytes({group.parentRank(previous)}));
      std::vector<std::byte> data;
      if (group.rank() == 0) {
        data = bytes({comm.rank() % 2, 42});
      }
      group.broadcast(data, 0);
      EXPECT_EQ(data, bytes({comm.rank() % 2, 42})) << "the broadcast of this rank's own group";
      const auto all = group.gather(bytes({comm.rank()}), group.size() - 1);
      if (group.rank() == group.size() - 1) {
        ASSERT_EQ(all.size(), members.size());
        for (std::size_t k = 0; k < all.size(); ++k) {
          EXPECT_EQ(all[k], bytes({members[k]}));
        }
      }
      // Odd ranks vote no in the group of odd ranks only.
      EXPECT_EQ(group.allOk(comm.rank() % 2 == 0), comm.rank() % 2 == 0);
      group.barrier();
      parallel::Trace trace;
      trace.compute("composite", 1);
      trace.send(next, 7, 1, 0);
      trace.receive(previous, 7, 1, 0);
      group.globalPeers(trace, 1);
      EXPECT_EQ(trace.events[0].peer, -1);
      EXPECT_EQ(trace.events[1].peer, group.parentRank(next));
      EXPECT_EQ(trace.events[2].peer, group.parentRank(previous));
      group.flush();
      ++checked;
    });
    EXPECT_EQ(checked, n);
  }
}

TEST(RankGroup, RefusesAGroupWithoutThisRankOrWithRepeatedRanks) {
  InProcessCluster::run(3, [&](Communicator& comm) {
    EXPECT_THROW(parallel::RankGroup(comm, {(comm.rank() + 1) % 3}), CommunicatorError);
    EXPECT_THROW(parallel::RankGroup(comm, {comm.rank(), comm.rank()}), CommunicatorError);
    EXPECT_THROW(parallel::RankGroup(comm, {comm.rank(), 3}), CommunicatorError);
    EXPECT_THROW(parallel::RankGroup(comm, {}), CommunicatorError);
  });
}
