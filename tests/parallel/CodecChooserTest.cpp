#include <parallel/Codec.h>
#include <parallel/CodecChooser.h>
#include <parallel/LinkModel.h>

#include <gtest/gtest.h>

#include <cmath>

using parallel::CodecChooser;
using parallel::codecCount;
using parallel::CodecId;
using parallel::CodingSample;
using parallel::Trace;

namespace {

// Which codecs auto may pick: the lossless ones, or all.
std::array<bool, codecCount> eligible(bool lossy) {
  std::array<bool, codecCount> out{};
  for (int c = 0; c < codecCount; ++c) {
    out[std::size_t(c)] = lossy || parallel::codecFor(CodecId(c)).lossless();
  }
  return out;
}

parallel::LinkModel link(double bytesPerSecond) {
  parallel::LinkModel l;
  l.bandwidth = bytesPerSecond;
  return l;
}

// A serial-compositing frame: every other rank draws, codes its image and
// sends `coded` bytes to rank 0, which decodes each.
std::vector<Trace> serialFrame(int ranks, std::int64_t coded, double compressMs, double decompressMs) {
  std::vector<Trace> t(static_cast<std::size_t>(ranks));
  for (int r = 0; r < ranks; ++r) {
    t[std::size_t(r)].rank = r;
    t[std::size_t(r)].compute("draw", 20);
  }
  for (int r = 1; r < ranks; ++r) {
    t[std::size_t(r)].compute("compress", compressMs);
    t[std::size_t(r)].send(0, 7, coded, 0);
    t[0].receive(r, 7, coded, 0);
    t[0].compute("decompress", decompressMs);
  }
  return t;
}

// A probe of `raw` bytes coded at `ratio`, `encodeMs` and `decodeMs` per uncoded MB.
CodingSample probe(double raw, double ratio, double encodeMsPerMB, double decodeMsPerMB) {
  return {raw, raw / ratio, encodeMsPerMB * raw / 1e6, decodeMsPerMB * raw / 1e6};
}

std::size_t at(CodecId c) { return std::size_t(c); }

// Every lossless codec probed: none, the RLEs, lz4, zstd at the given ratios, equal speeds.
std::array<CodingSample, codecCount> probes(double rle64, double rleComponent, double rleSwizzle, double lz4,
                                            double zstd, double msPerMB = 2) {
  std::array<CodingSample, codecCount> p{};
  p[at(CodecId::none)] = probe(1e6, 1, msPerMB, msPerMB);
  p[at(CodecId::rle64)] = probe(1e6, rle64, msPerMB, msPerMB);
  p[at(CodecId::rleComponent)] = probe(1e6, rleComponent, msPerMB, msPerMB);
  p[at(CodecId::rleSwizzle)] = probe(1e6, rleSwizzle, msPerMB, msPerMB);
  p[at(CodecId::lz4)] = probe(1e6, lz4, msPerMB, msPerMB);
  p[at(CodecId::zstd)] = probe(1e6, zstd, msPerMB, msPerMB);
  return p;
}

} // namespace

TEST(CodecChooser, BeforeAnyFrameItPicksLz4AndProbesEveryEligibleCodecThenOneInTurn) {
  CodecChooser lossless(eligible(false), link(115e6));
  EXPECT_EQ(lossless.pick(), CodecId::lz4);
  std::uint16_t all = 0;
  for (int c = 0; c < codecCount; ++c) {
    if (parallel::codecFor(CodecId(c)).lossless()) {
      all = std::uint16_t(all | (1U << c));
    }
  }
  EXPECT_EQ(lossless.probes(), all) << "every lossless codec, never a lossy one";
  ASSERT_TRUE(lossless.learn(CodecId::lz4, probes(1.5, 2, 2.5, 2, 3), {}, serialFrame(3, 0, 0, 0)).ok());
  std::uint16_t seen = 0;
  for (int i = 0; i < 12; ++i) {
    const std::uint16_t bits = lossless.probes();
    EXPECT_EQ(bits & (bits - 1), 0) << "one codec a frame";
    EXPECT_NE(bits & all, 0) << "an eligible one";
    seen = std::uint16_t(seen | bits);
  }
  EXPECT_EQ(seen, all) << "in turn, every one";

  CodecChooser lossy(eligible(true), link(115e6));
  EXPECT_EQ(lossy.probes(), (1U << codecCount) - 1);
}

TEST(CodecChooser, OnASlowLinkTheBestRatioWinsAndTheFramesOwnCodecIsPredictedAsModelled) {
  const parallel::LinkModel slow = link(10e6);
  CodecChooser chooser(eligible(false), slow);
  // Sent with lz4 at ratio 2 as probed: 5 ranks, 1 MB uncoded each.
  const auto frame = serialFrame(5, 500000, 2, 2);
  ASSERT_TRUE(chooser.learn(CodecId::lz4, probes(1.5, 2.2, 2.4, 2, 4), {4e6, 2e6, 0, 0}, frame).ok());
  EXPECT_EQ(chooser.pick(), CodecId::zstd);
  const auto modelled = parallel::replay(frame, slow);
  ASSERT_TRUE(modelled.ok());
  EXPECT_DOUBLE_EQ(chooser.predictedMs(CodecId::lz4), modelled->frameMs);
  // zstd halves every message: 4 transfers of 250 kB instead of 500 kB.
  EXPECT_NEAR(chooser.predictedMs(CodecId::zstd), modelled->frameMs - 4 * slow.transferMs(250000) + 4 * 0.05, 1e-6);
  EXPECT_GT(chooser.predictedMs(CodecId::none), chooser.predictedMs(CodecId::rle64));
  EXPECT_TRUE(std::isnan(chooser.predictedMs(CodecId::yuv420))) << "not eligible";
}

TEST(CodecChooser, OnAFastLinkTheCheapestToCodeAndDecodeWins) {
  CodecChooser chooser(eligible(false), link(100e9));
  auto p = probes(1.5, 2.2, 2.4, 2, 4, 4);
  p[at(CodecId::rleSwizzle)] = probe(1e6, 2.4, 1, 0.5); // the fastest; zstd the best ratio
  p[at(CodecId::zstd)] = probe(1e6, 4, 8, 4);
  ASSERT_TRUE(chooser.learn(CodecId::lz4, p, {4e6, 2e6, 0, 0}, serialFrame(5, 500000, 4, 4)).ok());
  EXPECT_EQ(chooser.pick(), CodecId::rleSwizzle);
  EXPECT_LT(chooser.predictedMs(CodecId::rleSwizzle), chooser.predictedMs(CodecId::lz4));
  EXPECT_GT(chooser.predictedMs(CodecId::zstd), chooser.predictedMs(CodecId::lz4));
}

TEST(CodecChooser, ItChoosesFromTheMessagesAsSentNotFromTheProbesAlone) {
  CodecChooser chooser(eligible(false), link(10e6));
  // The probes rank zstd (4) over rle-component (3)...
  const auto p = probes(1.5, 3, 2.5, 2, 4);
  ASSERT_TRUE(chooser.learn(CodecId::none, p, {4e6, 4e6, 0, 0}, serialFrame(5, 1000000, 2, 2)).ok());
  ASSERT_EQ(chooser.pick(), CodecId::zstd);
  // ...but zstd's messages come out at 1.5, not 4; rle-component, never sent,
  // takes zstd's correction (3 * 1.5 / 4) and stays behind.
  ASSERT_TRUE(chooser.learn(CodecId::zstd, {}, {4e6, 4e6 / 1.5, 0, 0}, serialFrame(5, 666667, 2, 2)).ok());
  EXPECT_NEAR(chooser.asSentOverProbed(CodecId::zstd).ratio, 1.5 / 4, 1e-9);
  EXPECT_EQ(chooser.asSentOverProbed(CodecId::rleComponent).samples, 0);
  EXPECT_EQ(chooser.pick(), CodecId::zstd);
  // rle-component sent once, at its probed 3: from then on its own correction counts.
  ASSERT_TRUE(chooser.learn(CodecId::rleComponent, {}, {4e6, 4e6 / 3, 0, 0}, serialFrame(5, 333333, 2, 2)).ok());
  EXPECT_EQ(chooser.pick(), CodecId::rleComponent);
  ASSERT_TRUE(chooser.learn(CodecId::rleComponent, {}, {4e6, 4e6 / 3, 0, 0}, serialFrame(5, 333333, 2, 2)).ok());
  EXPECT_EQ(chooser.pick(), CodecId::rleComponent) << "zstd predicted at its sent 1.5";
  EXPECT_LT(chooser.predictedMs(CodecId::rleComponent), chooser.predictedMs(CodecId::zstd));
}

TEST(CodecChooser, AFrameWithoutMessagesKeepsThePick) {
  CodecChooser chooser(eligible(false), link(10e6));
  ASSERT_TRUE(
      chooser.learn(CodecId::lz4, probes(1.5, 3, 2.5, 2, 4), {4e6, 2e6, 0, 0}, serialFrame(5, 500000, 2, 2)).ok());
  const double zstd = chooser.predictedMs(CodecId::zstd);
  ASSERT_TRUE(chooser.learn(CodecId::zstd, {}, {}, serialFrame(1, 0, 0, 0)).ok());
  EXPECT_EQ(chooser.pick(), CodecId::zstd);
  EXPECT_EQ(chooser.predictedMs(CodecId::zstd), zstd);
}

TEST(CodecChooser, BadFiguresAreRefusedAndChangeNothing) {
  CodecChooser chooser(eligible(false), link(10e6));
  const auto good = probes(1.5, 3, 2.5, 2, 4);
  const auto frame = serialFrame(5, 500000, 2, 2);
  const CodingSample sent{4e6, 2e6, 0, 0};
  ASSERT_TRUE(chooser.learn(CodecId::lz4, good, sent, frame).ok());
  const auto expectRefused = [&](CodecId used, const std::array<CodingSample, codecCount>& p, const CodingSample& s,
                                 const std::vector<Trace>& t, const char* what) {
    const auto r = chooser.learn(used, p, s, t);
    EXPECT_FALSE(r.ok()) << what;
    EXPECT_EQ(chooser.pick(), CodecId::zstd) << what;
    EXPECT_EQ(chooser.probed(CodecId::zstd).samples, 1) << what;
    EXPECT_EQ(chooser.asSentOverProbed(CodecId::lz4).samples, 1) << what;
  };
  auto nan = good;
  nan[at(CodecId::rle64)].encodeMs = std::nan("");
  expectRefused(CodecId::lz4, nan, sent, frame, "a NaN probe");
  auto negative = good;
  negative[at(CodecId::zstd)].codedBytes = -1;
  expectRefused(CodecId::lz4, negative, sent, frame, "a negative probe");
  auto nothing = good;
  nothing[at(CodecId::zstd)].codedBytes = 0;
  expectRefused(CodecId::lz4, nothing, sent, frame, "bytes coded into none");
  auto lossy = good;
  lossy[at(CodecId::yuv420)] = probe(1e6, 6, 1, 1);
  expectRefused(CodecId::lz4, lossy, sent, frame, "a probe of a codec auto may not pick");
  expectRefused(CodecId::yuv420Rle, good, sent, frame, "a frame sent with a codec auto may not pick");
  expectRefused(CodecId::lz4, good, {4e6, 0, 0, 0}, frame, "messages coded into none");
  expectRefused(CodecId::lz4, good, {std::nan(""), 1, 0, 0}, frame, "a NaN message size");
  // Finite but out of bounds: what another rank could send.
  auto huge = good;
  huge[at(CodecId::zstd)] = {1e300, 1, 0, 0};
  expectRefused(CodecId::lz4, huge, sent, frame, "more bytes than a double counts");
  auto tiny = good;
  tiny[at(CodecId::zstd)].codedBytes = 1e-300;
  expectRefused(CodecId::lz4, tiny, sent, frame, "a ratio of 10^306");
  auto expanded = good;
  expanded[at(CodecId::zstd)].codedBytes = 1e10;
  expectRefused(CodecId::lz4, expanded, sent, frame, "coded 10^4 times larger");
  auto slow = good;
  slow[at(CodecId::zstd)].encodeMs = 1e300;
  expectRefused(CodecId::lz4, slow, sent, frame, "a probe of 10^300 ms");
  expectRefused(CodecId::lz4, good, {4e6, 4e-10, 0, 0}, frame, "messages as sent at 10^16");
  auto unmatched = frame;
  unmatched[0].receive(3, 9, 10, 0);
  expectRefused(CodecId::lz4, good, sent, unmatched, "a receive no send matches");
}

TEST(CodecChooser, ACodecPredictedCloseToTheBestIsTriedOnceAndKeptWhenItsMessagesComeOutBetter) {
  CodecChooser chooser(eligible(false), link(10e6));
  ASSERT_TRUE(
      chooser.learn(CodecId::none, probes(1.5, 2, 3.8, 2.5, 4), {4e6, 4e6, 0, 0}, serialFrame(5, 1000000, 2, 2)).ok());
  EXPECT_LT(chooser.predictedMs(CodecId::zstd), chooser.predictedMs(CodecId::rleSwizzle));
  EXPECT_EQ(chooser.pick(), CodecId::rleSwizzle) << "within 10 % of zstd and never sent: a trial";
  // Its messages come out at 1.2x its probes: 4.56.
  ASSERT_TRUE(chooser.learn(CodecId::rleSwizzle, {}, {4e6, 4e6 / 4.56, 0, 0}, serialFrame(5, 219298, 2, 2)).ok());
  EXPECT_NEAR(chooser.asSentOverProbed(CodecId::rleSwizzle).ratio, 1.2, 1e-9);
  EXPECT_EQ(chooser.pick(), CodecId::zstd) << "never sent, zstd borrows rle-swizzle's 1.2: 4.8";
  ASSERT_TRUE(chooser.learn(CodecId::zstd, {}, {4e6, 1e6, 0, 0}, serialFrame(5, 250000, 2, 2)).ok());
  EXPECT_EQ(chooser.pick(), CodecId::rleSwizzle) << "as sent, 4.56 against zstd's 4";
}

TEST(CodecChooser, ACodecNotSentFor32FramesIsTriedAgainAndAFrameWithoutMessagesDoesNotCountAsSent) {
  CodecChooser chooser(eligible(false), link(10e6));
  // As above: rle-swizzle tried and kept at 4.56 as sent; zstd's messages
  // come out at 4.4, close behind.
  ASSERT_TRUE(
      chooser.learn(CodecId::none, probes(1.5, 2, 3.8, 2.5, 4), {4e6, 4e6, 0, 0}, serialFrame(5, 1000000, 2, 2)).ok());
  const auto swizzleFrame = serialFrame(5, 219298, 2, 2);
  const CodingSample swizzleSent{4e6, 4e6 / 4.56, 0, 0};
  ASSERT_TRUE(chooser.learn(CodecId::rleSwizzle, {}, swizzleSent, swizzleFrame).ok());
  ASSERT_EQ(chooser.pick(), CodecId::zstd);
  ASSERT_TRUE(chooser.learn(CodecId::zstd, {}, {4e6, 4e6 / 4.4, 0, 0}, serialFrame(5, 227273, 2, 2)).ok());
  ASSERT_EQ(chooser.pick(), CodecId::rleSwizzle); // zstd last sent in the 3rd frame
  ASSERT_LE(chooser.predictedMs(CodecId::zstd), 1.10 * chooser.predictedMs(CodecId::rleSwizzle));
  for (int frame = 4; frame < 35; ++frame) {
    ASSERT_TRUE(chooser.learn(CodecId::rleSwizzle, {}, swizzleSent, swizzleFrame).ok());
    ASSERT_EQ(chooser.pick(), CodecId::rleSwizzle) << "frame " << frame << ": zstd's own correction still counts";
  }
  ASSERT_TRUE(chooser.learn(CodecId::rleSwizzle, {}, swizzleSent, swizzleFrame).ok());
  EXPECT_EQ(chooser.pick(), CodecId::zstd) << "32 frames unsent: stale, tried again";
  // The trial falls on a frame without messages: zstd stays stale, and is
  // tried again once the 4 frames between trials are over.
  ASSERT_TRUE(chooser.learn(CodecId::zstd, {}, {}, serialFrame(1, 0, 0, 0)).ok());
  EXPECT_EQ(chooser.pick(), CodecId::rleSwizzle);
  for (int frame = 37; frame < 39; ++frame) {
    ASSERT_TRUE(chooser.learn(CodecId::rleSwizzle, {}, swizzleSent, swizzleFrame).ok());
    ASSERT_EQ(chooser.pick(), CodecId::rleSwizzle) << "frame " << frame << ": one trial each 4 frames";
  }
  ASSERT_TRUE(chooser.learn(CodecId::rleSwizzle, {}, swizzleSent, swizzleFrame).ok());
  EXPECT_EQ(chooser.pick(), CodecId::zstd) << "still stale: the frame without messages did not count";
}
