#include <parallel/LinkModel.h>

#include <gtest/gtest.h>

using parallel::LinkModel;
using parallel::replay;
using parallel::Trace;

namespace {

std::vector<Trace> ranks(int n) {
  std::vector<Trace> traces(static_cast<std::size_t>(n));
  for (int r = 0; r < n; ++r) {
    traces[std::size_t(r)].rank = r;
  }
  return traces;
}

const LinkModel oneGbit;
constexpr std::int64_t megabyte = 1000000;
const double transfer = 1e3 * (50e-6 + double(megabyte) / 115e6); // ms

} // namespace

TEST(LinkModel, OneTransferTakesLatencyPlusBytesOverBandwidth) {
  auto t = ranks(2);
  t[0].send(1, 5, megabyte, 0);
  t[1].receive(0, 5, megabyte, 0);
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->finishMs[1], transfer, 1e-9);
  EXPECT_NEAR(r->finishMs[0], transfer, 1e-9) << "the sender finishes when its send has left";
  EXPECT_NEAR(r->frameMs, transfer, 1e-9);
  EXPECT_NEAR(oneGbit.transferMs(double(megabyte)), transfer, 1e-12);
}

TEST(LinkModel, ComputeAdvancesTheClockAndATransferStartsWhenItsSenderPostsIt) {
  auto t = ranks(2);
  t[0].compute("draw", 10);
  t[0].send(1, 5, megabyte, 0);
  t[1].compute("draw", 3);
  t[1].receive(0, 5, megabyte, 0);
  t[1].compute("composite", 2);
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->finishMs[1], 10 + transfer + 2, 1e-9);
}

TEST(LinkModel, AMessageThatArrivedEarlyCostsTheReceiverNothing) {
  auto t = ranks(2);
  t[0].send(1, 5, 1000, 0);
  t[1].compute("draw", 50);
  t[1].receive(0, 5, 1000, 0);
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->finishMs[1], 50, 1e-9);
}

TEST(LinkModel, TwoSendersIntoOneReceiverSerialise) {
  auto t = ranks(3);
  t[1].send(0, 5, megabyte, 0);
  t[2].send(0, 5, megabyte, 0);
  t[0].receive(1, 5, megabyte, 0);
  t[0].receive(2, 5, megabyte, 0);
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->finishMs[0], 2 * transfer, 1e-9);
  EXPECT_NEAR(r->finishMs[1], transfer, 1e-9) << "rank 1 posted first (ties to the lower rank)";
  EXPECT_NEAR(r->finishMs[2], 2 * transfer, 1e-9);
}

TEST(LinkModel, OneSenderToTwoReceiversSerialisesOnItsOutgoingLink) {
  auto t = ranks(3);
  t[0].send(1, 5, megabyte, 0);
  t[0].send(2, 5, megabyte, 0);
  t[1].receive(0, 5, megabyte, 0);
  t[2].receive(0, 5, megabyte, 0);
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->finishMs[1], transfer, 1e-9);
  EXPECT_NEAR(r->finishMs[2], 2 * transfer, 1e-9);
}

TEST(LinkModel, ARingOfTransfersOverlaps) {
  const int n = 6;
  auto t = ranks(n);
  for (int r = 0; r < n; ++r) {
    t[std::size_t(r)].send((r + 1) % n, 5, megabyte, 0);
    t[std::size_t(r)].receive((r + n - 1) % n, 5, megabyte, 0);
  }
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->frameMs, transfer, 1e-9) << "every link direction carries one transfer at the same time";
}

TEST(LinkModel, FlushWaitsForTheLastPostedTransfer) {
  auto t = ranks(2);
  t[0].send(1, 5, megabyte, 0);
  t[0].flush(0);
  t[0].compute("draw", 1);
  t[1].receive(0, 5, megabyte, 0);
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->finishMs[0], transfer + 1, 1e-9);
}

TEST(LinkModel, MatchesMessagesByTagAndOrder) {
  auto t = ranks(2);
  t[0].send(1, 7, megabyte, 0);
  t[0].send(1, 8, 100, 0);
  t[1].receive(0, 8, 100, 0);
  t[1].compute("composite", 1);
  t[1].receive(0, 7, megabyte, 0);
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  const double small = 1e3 * (50e-6 + 100 / 115e6);
  EXPECT_NEAR(r->finishMs[1], transfer + small + 1, 1e-9) << "tag 8 waits behind tag 7 on the link";
}

TEST(LinkModel, ASendToItselfUsesNoLink) {
  auto t = ranks(1);
  t[0].compute("draw", 2);
  t[0].send(0, 1, megabyte, 0);
  t[0].receive(0, 1, megabyte, 0);
  const auto r = replay(t);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->frameMs, 2, 1e-9);
}

TEST(LinkModel, AnUnmatchedReceiveIsAnErrorNotAHang) {
  auto t = ranks(3);
  t[0].receive(1, 5, 10, 0);
  t[1].receive(2, 5, 10, 0);
  t[2].receive(0, 5, 10, 0);
  const auto r = replay(t);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("never sent"), std::string::npos) << r.error();
}

TEST(LinkModel, AnUnmatchedSendOrABadPeerIsAnError) {
  auto t = ranks(2);
  t[0].send(1, 5, 10, 0);
  EXPECT_FALSE(replay(t).ok());
  auto bad = ranks(2);
  bad[0].send(2, 5, 10, 0);
  EXPECT_FALSE(replay(bad).ok());
  auto misnumbered = ranks(2);
  misnumbered[1].rank = 0;
  EXPECT_FALSE(replay(misnumbered).ok());
  EXPECT_FALSE(replay(ranks(2), LinkModel{0.0, 1e-6}).ok());
}

TEST(LinkModel, IsDeterministic) {
  const int n = 5;
  auto t = ranks(n);
  for (int r = 0; r < n; ++r) {
    for (int k = 1; k < n; ++k) {
      t[std::size_t(r)].send((r + k) % n, 9, megabyte * k, 0);
    }
    for (int k = 0; k < n; ++k) {
      if (k != r) {
        t[std::size_t(r)].receive(k, 9, megabyte * ((r - k + n) % n), 0);
      }
    }
  }
  const auto a = replay(t);
  const auto b = replay(t);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->finishMs, b->finishMs);
}
