#pragma once
// What the three compositors share: the message they exchange (a partial
// image plus the status and depth flag that travel with the data to root),
// the dense accumulator they composite into, timed communication, and the
// planner that mirrors their events for plan().

#include <parallel/Communicator.h>
#include <parallel/Compositor.h>
#include <parallel/PixelRegion.h>
#include <parallel/Trace.h>

#include "Clock.h"

#include <terrain/Camera.h>
#include <terrain/Image.h>
#include <terrain/Result.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace parallel::detail {

using terrain::ScreenRect;

// The first failure seen so far: the lowest rank whose input (or message) was bad.
struct Status {
  int rank = -1;
  std::string message;
  bool ok() const { return rank < 0; }
  void keepFirst(const Status& other) {
    if (!other.ok() && (ok() || other.rank < rank)) {
      *this = other;
    }
  }
};

// One compositing message: wire format u32 magic "PTCM", i32 status rank
// (-1: ok), u8 anyDepth, 3 bytes 0, u32 message length, message, then the
// partial image (PixelRegion.h).
struct Contribution {
  Status status;
  bool anyDepth = false; // some rank behind this data has a non-empty region with depth
  PartialImage image;
};

// This rank's input after checking: on a bad image, the status names this
// rank and the regions are dropped (the size too, when it is out of range),
// so the rank still takes part in the message pattern.
class LocalInput {
public:
  LocalInput(const PartialImage& mine, int rank);
  LocalInput(const LocalInput&) = delete;
  LocalInput& operator=(const LocalInput&) = delete;
  const Status& status() const { return status_; }
  bool anyDepth() const { return anyDepth_; }
  const PartialImage& image() const { return mine_ != nullptr ? *mine_ : empty_; }
  int width() const { return image().width; }
  int height() const { return image().height; }

private:
  Status status_;
  bool anyDepth_ = false;
  const PartialImage* mine_ = nullptr; // null when mine is bad
  PartialImage empty_;                 // then: its size when valid, else 0x0, and no regions
};

// Row band i of n over the viewport: rows [floor(i*h/n), floor((i+1)*h/n)).
ScreenRect rowBand(int width, int height, int n, int i);
using terrain::intersect;
bool inside(ScreenRect inner, ScreenRect outer); // an empty inner is inside anything

// A dense buffer over `rect`. depth holds what wins so far: 0 nothing (the
// background), +infinity a colour-only region, else the nearest depth.
struct Accumulator {
  ScreenRect rect;
  std::vector<std::uint8_t> rgba;
  std::vector<float> depth;
  explicit Accumulator(ScreenRect r);
};

// `in` (clipped to acc.rect) from ranks after everything in acc: wins where strictly nearer.
void mergeLater(Accumulator& acc, const PixelRegion& in);
// `in` from ranks before everything in acc: wins where at least as near.
void mergeEarlier(Accumulator& acc, const PixelRegion& in);
// The bounding box of the pixels of acc inside `within` that hold something (depth > 0).
ScreenRect coveredBounds(const Accumulator& acc, ScreenRect within);
// acc's raw pixels and depth inside sub (for a partner that composites further).
PixelRegion extract(const Accumulator& acc, ScreenRect sub);
// The final pixels inside sub: background where nothing won; depth (when
// withDepth) the winning depth, 0 for background and colour-only pixels.
PixelRegion finish(const Accumulator& acc, ScreenRect sub, std::array<std::uint8_t, 4> background, bool withDepth);
// The same, written straight into the final image (depth when it has depth).
void finishInto(terrain::Image& image, const Accumulator& acc, ScreenRect sub, std::array<std::uint8_t, 4> background);
// A copy of the part of `region` inside sub (empty rect: no pixels).
PixelRegion clip(const PixelRegion& region, ScreenRect sub);
// Copies a finished region into the final image (depth only when both have
// it; the image gains depth with the first piece whose sender saw depth).
void assembleInto(terrain::Image& image, const PixelRegion& region, bool anyDepth);
terrain::Image blankImage(int width, int height, bool withDepth);
// The background colour everywhere (depth 0 when withDepth): where root
// assembles pieces that may cover only part of their area.
terrain::Image backgroundImage(int width, int height, bool withDepth, std::array<std::uint8_t, 4> background);

// Status errors for received data. A finished piece is at most one region
// inside its expected area (the bounding box of what was drawn there).
Status checkInsideArea(const PartialImage& got, ScreenRect area, int from, std::string_view what);
Status checkPiece(const PartialImage& got, ScreenRect expected, int from);

// Communication that records itself in the trace.
class TimedComm {
public:
  TimedComm(Communicator& comm, Trace& trace, const RegionEncoding& encoding = {})
      : comm_(comm), trace_(trace), encoding_(encoding) {}
  int rank() const { return comm_.rank(); }
  const RegionEncoding& encoding() const { return encoding_; } // of every message this rank sends
  int size() const { return comm_.size(); }
  void post(int to, int tag, std::vector<std::byte> bytes);
  // A contribution in this rank's encoding (the caller times it), counted
  // in the trace's raw and coded message bytes.
  std::vector<std::byte> encode(const Status& status, bool anyDepth, const PartialImage& image);
  std::vector<std::byte> receive(int from, int tag);
  void flush();
  template <typename F> auto cpu(std::string_view stageName, F&& f) {
    const double start = threadCpuMs();
    if constexpr (std::is_void_v<decltype(f())>) {
      f();
      trace_.compute(stageName, threadCpuMs() - start);
    } else {
      auto result = f();
      trace_.compute(stageName, threadCpuMs() - start);
      return result;
    }
  }

private:
  Communicator& comm_;
  Trace& trace_;
  RegionEncoding encoding_;
};

// Encodes (stage compress, with comm's encoding) and posts a contribution.
void postContribution(TimedComm& comm, int to, int tag, const Status& status, bool anyDepth, const PartialImage& image);
// Receives and parses (stage decompress) rank `from`'s contribution; a
// damaged message or one for another viewport size becomes a status naming
// `from`, with no regions.
Contribution receiveContribution(TimedComm& comm, int from, int tag, int width, int height);

std::vector<std::byte> encodeContribution(const Status& status, bool anyDepth, const PartialImage& image,
                                          const RegionEncoding& encoding);
terrain::Result<Contribution> parseContribution(std::span<const std::byte> bytes);

// Every rank gets the same root, so a bad one fails everywhere before any message.
terrain::Result<void> checkRoot(int root, int ranks);
// Root's answer.
terrain::Result<terrain::Image> rootResult(const Status& status, terrain::Image image);
terrain::Result<terrain::Image> nonRootResult(const Status& mine);

// The end of every compositor that composites pieces of the rows on several
// ranks (direct-send, binary-swap, radix-k). What this rank holds: its
// accumulator (none: it holds no piece) with its finished piece `area`, the
// status and depth flag seen so far.
struct Held {
  const Accumulator* acc = nullptr;
  ScreenRect area;
  Status status;
  bool anyDepth = false;
};
// The piece a rank sends to root: its rank and the rows it holds.
struct ExpectedPiece {
  int from = 0;
  ScreenRect area;
};
// A rank other than root sends the bounding box of what was drawn in its
// piece (finished; depth when rootDepth) to root on `tag` and returns
// nonRootResult(local); root starts from the background, copies its own
// piece and assembles every other one of `pieces` as it arrives, each
// checked against its area.
terrain::Result<terrain::Image> deliverPieces(TimedComm& net, const Held& held, const LocalInput& local, int root,
                                              bool rootDepth, const std::vector<ExpectedPiece>& pieces, int tag);

// What every compositor's composite() shares: the root checked (the same on
// every rank, so a bad one fails everywhere before any message), then this
// rank's part of the exchange (exchange) over a communicator that records
// itself in the trace, with its input checked (LocalInput).
class ExchangeCompositor : public Compositor {
public:
  using Compositor::composite;
  terrain::Result<terrain::Image> composite(Communicator& comm, const PartialImage& mine,
                                            const RegionEncoding& encoding, int root, Trace& trace) final {
    if (auto ok = checkRoot(root, comm.size()); !ok) {
      return terrain::fail(ok.error());
    }
    TimedComm net(comm, trace, encoding);
    const LocalInput local(mine, comm.rank());
    return exchange(net, local, root);
  }

protected:
  // This rank's part (net.rank()), root valid; the background of the frame
  // is net.encoding().background.
  virtual terrain::Result<terrain::Image> exchange(TimedComm& net, const LocalInput& local, int root) = 0;
};

// Builds the traces plan() returns, with the same events composite() records.
class Planner {
public:
  Planner(int ranks, const ScheduleModel& model);
  const ScheduleModel& model() const { return model_; }
  // The size of a message carrying `pixels` pixels in one region (none when 0).
  static std::int64_t messageBytes(double pixels, bool withDepth);
  // A message of `bytes` uncoded: coded (model().encodeMsPerMB) and sent
  // as codedBytes(bytes); received and decoded (decodeMsPerMB).
  void send(int from, int to, int tag, std::int64_t bytes);
  void receive(int at, int from, int tag, std::int64_t bytes);
  std::int64_t codedBytes(std::int64_t bytes) const;               // bytes / model().codecRatio
  void clear(int at, double pixels);                               // a new accumulator (stage composite)
  void composite(int at, double pixels, double clearedPixels = 0); // depth tests, after clearing an accumulator
  // Root's image: a frame of `framePixels` made at the assembly rate (the
  // background and root's own finished part), and `copiedPixels` copied in
  // at the copy rate (ScheduleModel::assembleNsPerByte, copyNsPerByte).
  void assemble(int at, double framePixels, double copiedPixels, bool withDepth);
  void flush(int at);
  // The end of a rank other than the root: its finished piece of `pixels`
  // (stage composite) sent to the root.
  void sendPiece(int at, int root, int tag, double pixels, bool withDepth);
  // The end of the root: the frame of `framePixels` assembled from each
  // other rank's piece (rank, pixels) as it arrives on `tag`.
  struct Piece {
    int from = 0;
    double pixels = 0;
  };
  void assemblePieces(int root, double framePixels, const std::vector<Piece>& pieces, int tag, bool withDepth);
  std::vector<Trace> take() { return std::move(traces_); }

private:
  double codingMs(double msPerMB, std::int64_t bytes) const;
  ScheduleModel model_;
  std::vector<Trace> traces_;
};

} // namespace parallel::detail
