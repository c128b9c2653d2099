#include <parallel/CodecChooser.h>

#include <parallel/Codec.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <string>

namespace parallel {

namespace {

double quotientOr(double num, double den, double otherwise) { return den > 0 ? num / den : otherwise; }

// What a sample may hold (figures come from other ranks): bytes a double
// counts exactly, CPU time under an hour, and a coded size between a
// thousandth and a billion times smaller than the uncoded one (a whole
// 1280x1024 frame of one colour codes 10^5 times smaller; headers alone on a
// few pixels, some ten times larger).
constexpr double kMaxBytes = 9007199254740992.0; // 2^53
constexpr double kMaxMs = 3.6e6;
constexpr double kMinRatio = 1e-3, kMaxRatio = 1e9;

// A sample's figures: ratio and ms per uncoded MB (the sample has raw bytes).
CodecChooser::Figures figuresOf(const CodingSample& s) {
  const double mb = s.rawBytes / 1e6;
  return {s.rawBytes / s.codedBytes, s.encodeMs / mb, s.decodeMs / mb, 1};
}

// Running means, half the weight on the newest (as the compositors' times).
void blend(CodecChooser::Figures& into, const CodecChooser::Figures& now) {
  if (into.samples == 0) {
    into = now;
    return;
  }
  into.ratio = 0.5 * into.ratio + 0.5 * now.ratio;
  into.encodeMsPerMB = 0.5 * into.encodeMsPerMB + 0.5 * now.encodeMsPerMB;
  into.decodeMsPerMB = 0.5 * into.decodeMsPerMB + 0.5 * now.decodeMsPerMB;
  ++into.samples;
}

// How `sent` came out against `probed`, figure by figure (1 where a probe
// figure is 0: its time under the clock's resolution).
CodecChooser::Figures over(const CodecChooser::Figures& sent, const CodecChooser::Figures& probed) {
  return {quotientOr(sent.ratio, probed.ratio, 1.0), quotientOr(sent.encodeMsPerMB, probed.encodeMsPerMB, 1.0),
          quotientOr(sent.decodeMsPerMB, probed.decodeMsPerMB, 1.0), 1};
}

// A codec's probed figures corrected by how its messages come out as sent.
CodecChooser::Figures corrected(const CodecChooser::Figures& probed, const CodecChooser::Figures& correction) {
  return {probed.ratio * correction.ratio, probed.encodeMsPerMB * correction.encodeMsPerMB,
          probed.decodeMsPerMB * correction.decodeMsPerMB, 1};
}

// The frame's traces with their messages re-coded: every message's bytes
// scaled by the frame's ratio over the codec's, its compress and decompress
// events by the codec's ms per uncoded MB over the frame's.
std::vector<Trace> recoded(const std::vector<Trace>& traces, const CodecChooser::Figures& codec,
                           const CodecChooser::Figures& frame) {
  const double bytes = frame.ratio / codec.ratio;
  const double encode = quotientOr(codec.encodeMsPerMB, frame.encodeMsPerMB, 1.0);
  const double decode = quotientOr(codec.decodeMsPerMB, frame.decodeMsPerMB, 1.0);
  std::vector<Trace> out = traces;
  for (Trace& t : out) {
    for (TraceEvent& e : t.events) {
      if (e.kind == EventKind::send || e.kind == EventKind::receive) {
        // Corrections compound, so a scale can be huge: the bytes stay
        // countable (and the codec, predicted at hours, unpicked).
        e.bytes = std::int64_t(std::llround(std::min(double(e.bytes) * bytes, kMaxBytes)));
      } else if (e.kind == EventKind::compute && e.stage == stage::compress) {
        e.ms *= encode;
      } else if (e.kind == EventKind::compute && e.stage == stage::decompress) {
        e.ms *= decode;
      }
    }
  }
  return out;
}

} // namespace

bool CodingSample::valid() const {
  const auto within = [](double v, double most) { return v >= 0 && v <= most; }; // false for NaN
  if (!within(rawBytes, kMaxBytes) || !within(codedBytes, kMaxBytes) || !within(encodeMs, kMaxMs) ||
      !within(decodeMs, kMaxMs)) {
    return false;
  }
  // No raw bytes: a probe of no pixels (its headers coded) or no messages.
  return rawBytes == 0 || (codedBytes > 0 && rawBytes >= kMinRatio * codedBytes && rawBytes <= kMaxRatio * codedBytes);
}

CodingSample& CodingSample::operator+=(const CodingSample& other) {
  rawBytes += other.rawBytes;
  codedBytes += other.codedBytes;
  encodeMs += other.encodeMs;
  decodeMs += other.decodeMs;
  return *this;
}

CodecChooser::CodecChooser(const std::array<bool, codecCount>& eligible, const LinkModel& link)
    : eligible_(eligible), link_(link) {
  assert(eligible_[std::size_t(CodecId::lz4)]);
  predicted_.fill(std::numeric_limits<double>::quiet_NaN());
}

std::uint16_t CodecChooser::probes() {
  std::uint16_t bits = 0;
  for (int c = 0; c < codecCount; ++c) {
    if (eligible_[std::size_t(c)] && probed_[std::size_t(c)].samples == 0) {
      bits = std::uint16_t(bits | (1U << c));
    }
  }
  for (int k = 0; k < codecCount && bits == 0; ++k) {
    const int c = (nextProbe_ + k) % codecCount;
    if (eligible_[std::size_t(c)]) {
      bits = std::uint16_t(1U << c);
      nextProbe_ = c + 1;
    }
  }
  return bits;
}

terrain::Result<void> CodecChooser::learn(CodecId used, const std::array<CodingSample, codecCount>& probed,
                                          const CodingSample& sent, const std::vector<Trace>& traces) {
  if (std::size_t(used) >= std::size_t(codecCount) || !eligible_[std::size_t(used)]) {
    return terrain::fail("auto codec: the frame was sent with codec " + std::to_string(int(used)) +
                         ", which auto may not pick");
  }
  if (!sent.valid()) {
    return terrain::fail("auto codec: the frame's messages as sent have negative or non-finite sizes, or coded "
                         "bytes of none");
  }
  std::array<Figures, codecCount> probes = probed_;
  for (std::size_t c = 0; c < probed.size(); ++c) {
    const CodingSample& s = probed[c];
    if (!s.valid() || (s.rawBytes > 0 && !eligible_[c])) {
      return terrain::fail("auto codec: the probe of codec " + std::to_string(c) +
                           " has negative or non-finite figures, or auto may not pick that codec");
    }
    if (s.rawBytes > 0) {
      blend(probes[c], figuresOf(s));
    }
  }
  std::array<Figures, codecCount> correction = correction_;
  std::array<double, codecCount> predicted = predicted_;
  if (sent.rawBytes > 0) {
    // The frame as sent: its ratio, and its compress and decompress stages per uncoded MB.
    CodingSample asSent = sent;
    asSent.encodeMs = asSent.decodeMs = 0;
    for (const Trace& t : traces) {
      asSent.encodeMs += t.stageMs(stage::compress);
      asSent.decodeMs += t.stageMs(stage::decompress);
    }
    const Figures frame = figuresOf(asSent);
    const Figures& usedProbed = probes[std::size_t(used)];
    // A codec never sent takes the frame's codec's correction of this frame.
    const Figures now = usedProbed.samples > 0 ? over(frame, usedProbed) : Figures{1, 1, 1, 1};
    for (int c = 0; c < codecCount; ++c) {
      predicted[std::size_t(c)] = std::numeric_limits<double>::quiet_NaN();
      const Figures& p = probes[std::size_t(c)];
      if (!eligible_[std::size_t(c)] || (CodecId(c) != used && p.samples == 0)) {
        continue;
      }
      Figures codec = frame; // the frame's own codec: replayed as it was
      if (CodecId(c) != used) {
        const Figures& k = correction_[std::size_t(c)].samples > 0 ? correction_[std::size_t(c)] : now;
        codec = corrected(p, k);
      }
      auto replayed = replay(recoded(traces, codec, frame), link_);
      if (!replayed) {
        return terrain::fail("auto codec: link model: " + replayed.error());
      }
      predicted[std::size_t(c)] = replayed->frameMs;
    }
    if (usedProbed.samples > 0) {
      blend(correction[std::size_t(used)], now);
      borrowed_ = now;
    }
  }
  probed_ = probes;
  correction_ = correction;
  predicted_ = predicted;
  ++frames_;
  if (sent.rawBytes > 0) { // a frame without messages taught nothing of its codec
    lastSent_[std::size_t(used)] = frames_;
  }
  int best = -1;
  for (int c = 0; c < codecCount; ++c) {
    const double ms = predicted_[std::size_t(c)];
    if (std::isfinite(ms) && (best < 0 || ms < predicted_[std::size_t(best)])) {
      best = c;
    }
  }
  if (best < 0) {
    return {};
  }
  pick_ = CodecId(best);
  // A trial: a codec predicted close to the best whose correction is
  // borrowed (never sent) or stale is sent once, to learn its own.
  int trial = -1;
  for (int c = 0; c < codecCount && frames_ - lastTrial_ >= kTrialEvery; ++c) {
    const double ms = predicted_[std::size_t(c)];
    const bool unknown = correction_[std::size_t(c)].samples == 0 || frames_ - lastSent_[std::size_t(c)] >= kStale;
    if (c != best && unknown && ms <= kTrialMargin * predicted_[std::size_t(best)] &&
        (trial < 0 || ms < predicted_[std::size_t(trial)])) {
      trial = c;
    }
  }
  if (trial >= 0) {
    pick_ = CodecId(trial);
    lastTrial_ = frames_;
  }
  return {};
}

std::optional<CodecFigures> CodecChooser::figures(CodecId codec) const {
  const Figures& p = probed_[std::size_t(codec)];
  if (p.samples == 0 || !(p.ratio > 0)) {
    return std::nullopt;
  }
  // A codec never sent borrows the last frame's codec's correction, as learn()'s predictions do.
  const Figures& c = correction_[std::size_t(codec)].samples > 0 ? correction_[std::size_t(codec)] : borrowed_;
  const Figures k = corrected(p, c);
  return CodecFigures{std::string(codecNames()[std::size_t(codec)]), k.ratio, k.encodeMsPerMB, k.decodeMsPerMB};
}

} // namespace parallel
