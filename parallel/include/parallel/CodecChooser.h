#pragma once
// CodecChooser: `codec = "auto"`, rank 0's choice of the codec of the next
// frame's compositing messages, from the messages as they were sent.
//
// After each frame rank 0 knows, from every rank:
// - the frame's messages as sent: their bytes uncoded and coded, and the
//   compress and decompress stages of each rank's trace;
// - the probes: after the frame each rank coded a sample of its own image
//   once more with the codecs the header asked for (all at first, then one a
//   frame in turn), so every codec has a running ratio and speed on this
//   run's images.
//
// The choice: the frame just drawn is replayed on the link model once per
// eligible codec, its messages re-coded, so every codec is compared on the
// same frame, messages and compositor (no frame-to-frame change of the path
// in the comparison). Re-coding with codec c scales every message's bytes
// by (the frame's ratio as sent) / (c's ratio), its compress events by c's
// encode time per uncoded MB over the one sent, and its decompress events
// likewise. c's figures are its probes' corrected by how its messages came
// out as sent the last times it was used (as sent / probed, a running mean):
// a probe codes a rank's own partial image, but direct-send and binary-swap
// also send composited bands, which code differently. A codec never sent yet
// takes the frame's codec's correction. The frame's own codec is replayed
// unchanged, so its prediction is the frame's modelled time. The next frame
// uses the codec with the lowest prediction; the first, before anything is
// known, uses lz4 (never far from the best in doc/compositing.md's table).
// A borrowed correction can hide a better codec, so a trial: a codec never
// sent, or not for 32 frames, whose prediction is within 10 % of the best
// is sent once (the cheapest such; at most one trial each 4 frames).
//
// Pure: no MPI, no GL; one instance on rank 0, not thread-safe.

#include <parallel/CodecId.h>
#include <parallel/LinkModel.h>
#include <parallel/Trace.h>

#include <terrain/Result.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace parallel {

// Bytes and CPU time of coding some pixel regions with one codec, summed over
// the ranks: a probe, or a frame's messages as sent (then the ms are unused).
struct CodingSample {
  double rawBytes = 0, codedBytes = 0;
  double encodeMs = 0, decodeMs = 0;
  // Every figure >= 0 and bounded (bytes under 2^53, ms under an hour), and
  // with raw bytes a coded size between 10^-9 and 10^3 times theirs.
  bool valid() const;
  CodingSample& operator+=(const CodingSample& other);
};

// A codec as the scaling model prices the messages with it (ScalingModel.h's
// Scenario::codec; a run's measured figures: figures() below).
struct CodecFigures {
  std::string name = "none";                     // none: raw messages
  double ratio = 1.0;                            // uncoded bytes over coded
  double encodeMsPerMB = -1, decodeMsPerMB = -1; // CPU ms per uncoded MB; < 0: the copy rate of raw messages
};

class CodecChooser {
public:
  // eligible[c]: auto may pick codec c (the lossless ones; all with lossy).
  // lz4 must be eligible (it is lossless).
  CodecChooser(const std::array<bool, codecCount>& eligible, const LinkModel& link);

  // The codec of the next frame's messages.
  CodecId pick() const { return pick_; }
  // The codecs every rank probes after the next frame (bit c: codec c):
  // every eligible one never probed, else the next eligible one in turn.
  std::uint16_t probes();

  // After a frame sent with `used`: its probes summed over the ranks (per
  // codec; rawBytes 0: not probed), its messages as sent summed over the
  // ranks (bytes only), and every rank's trace of it. Learns, predicts every
  // eligible codec on this frame and sets pick(). An invalid sample, a probe
  // of an ineligible codec or traces the link model cannot replay give an
  // error and change nothing.
  terrain::Result<void> learn(CodecId used, const std::array<CodingSample, codecCount>& probed,
                              const CodingSample& sent, const std::vector<Trace>& traces);

  struct Figures {
    double ratio = 0;                            // uncoded bytes over coded
    double encodeMsPerMB = 0, decodeMsPerMB = 0; // CPU ms per uncoded MB
    int samples = 0;                             // 0: none yet
  };
  // A codec's running figures from its probes.
  const Figures& probed(CodecId codec) const { return probed_[std::size_t(codec)]; }
  // Its messages as sent over its probes, each figure a running mean of the
  // frames it was used in (samples 0: never sent since it was first probed).
  const Figures& asSentOverProbed(CodecId codec) const { return correction_[std::size_t(codec)]; }
  // The last frame's modelled time re-coded with the codec (ms); NaN: not predicted.
  double predictedMs(CodecId codec) const { return predicted_[std::size_t(codec)]; }
  bool eligible(CodecId codec) const { return eligible_[std::size_t(codec)]; }
  // A codec as the scaling model prices it: its probed figures corrected by
  // its messages as sent (a codec never sent: by the last frame's codec's,
  // as the predictions above); nullopt: never probed.
  std::optional<CodecFigures> figures(CodecId codec) const;

private:
  std::array<bool, codecCount> eligible_{};
  LinkModel link_;
  CodecId pick_ = CodecId::lz4;
  std::array<Figures, codecCount> probed_{};
  std::array<Figures, codecCount> correction_{};
  Figures borrowed_{1, 1, 1, 0}; // the last frame's codec's correction: a codec never sent takes it
  std::array<double, codecCount> predicted_{};
  int nextProbe_ = 0;
  // Trials (see the top): within 10 % of the best prediction, at most one
  // each 4 frames, a correction stale after 32 frames unsent.
  static constexpr double kTrialMargin = 1.10;
  static constexpr int kTrialEvery = 4;
  static constexpr int kStale = 32;
  int frames_ = 0;                         // frames learned
  int lastTrial_ = -kTrialEvery;           // the frame of the last trial
  std::array<int, codecCount> lastSent_{}; // per codec: the last frame sent with it (0: never)
};

} // namespace parallel
