#pragma once
// Compositor: assembles the ranks' partial images into one frame on a root
// rank. One algorithm per file (SerialCompositor.cpp, DirectSendCompositor.cpp,
// BinarySwapCompositor.cpp, RadixKCompositor.cpp), picked by name. See doc/compositing-core.md.
//
// The result, identical bit for bit for every algorithm: per pixel, the
// colour of the lowest rank among those with the largest depth (reversed-Z:
// larger is nearer), or the background colour where every rank has depth 0
// (sky) or no region. A region without depth counts as nearest where it
// covers (it is copied as it is: sort-first assembly of disjoint strips, where
// a covered pixel beats background). Within one rank the earlier region wins
// ties. The root's image has depth when some rank sent a non-empty region
// with depth (and CompositorOptions::rootDepth): the winning depth, or 0 for
// background and for pixels won by a colour-only region.
//
// Errors: every rank checks its partial image (checkPartialImage) and every
// message it receives. The message pattern depends only on the rank count
// and the root, never on the data, so a bad input anywhere never hangs a
// rank: the bad rank returns its error, carries on with an empty image and
// the failure travels with the data to the root, which returns an error
// naming the lowest bad rank. Other ranks return an empty Image. A root
// outside the ranks is an error on every rank, before any message.
//
// Trace (appended to the caller's): every transfer (send/receive events with
// peer, tag and bytes, the wall time blocked in receive as `wait`, posting
// and flushing as `transmit`), and the calling thread's CPU time (so that
// in-process ranks do not mix) of encoding (`compress`), parsing
// (`decompress`), depth compositing (`composite`) and copying into the final
// image on root (`assemble`).
//
// Tags 100-199 (tags::compositingBegin): serial 100, direct-send 110-111,
// binary-swap 120-160, radix-k 165-199.
//
// A compositor holds no per-frame state; one rank's compositor is called
// from that rank's thread.

#include <parallel/Codec.h>
#include <parallel/Communicator.h>
#include <parallel/LinkModel.h>
#include <parallel/PixelRegion.h>
#include <parallel/Trace.h>

#include <terrain/Image.h>
#include <terrain/Result.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace parallel {

// What `plan` (and so `auto`) assumes about a frame.
struct ScheduleModel {
  int width = 1280; // the frame size auto plans for: the configured viewport
  int height = 1024;
  double coverage = 1.0;            // share of the viewport each rank's regions cover (sort-last: 1, sort-first: 1/N)
  bool depth = true;                // the ranks send depth (sort-last)
  double compositeNsPerPixel = 3.0; // CPU to depth-test one incoming pixel (measured here at 1280x1024: 3-4 ns)
  double copyNsPerByte = 0.3;       // CPU to encode, parse or assemble one byte (measured here: 0.2-0.3 ns)
  double assembleNsPerByte = -1;    // CPU to make one byte of root's image (background, own part); < 0: copyNsPerByte
  // The messages' codec (the scaling model's scenarios, auto's candidates):
  // a message of B uncoded bytes goes as B / codecRatio, coded and decoded
  // at these CPU ms per uncoded MB (< 0: copyNsPerByte, as raw messages).
  double codecRatio = 1.0;
  double encodeMsPerMB = -1, decodeMsPerMB = -1;
};

class Compositor {
public:
  virtual ~Compositor() = default;
  virtual std::string_view name() const = 0;

  // Collective. Every rank passes its partial image (the same width and
  // height everywhere) and the same encoding: the codec of every message it
  // sends (the lossy ones recode at every step that sends composited
  // pixels; depth is always exact) and the background colour. On root
  // returns the full composited image; elsewhere an empty Image (or this
  // rank's own error).
  virtual terrain::Result<terrain::Image> composite(Communicator& comm, const PartialImage& mine,
                                                    const RegionEncoding& encoding, int root, Trace& trace) = 0;
  // The same, uncoded (CodecId::none).
  terrain::Result<terrain::Image> composite(Communicator& comm, const PartialImage& mine,
                                            std::array<std::uint8_t, 4> background, int root, Trace& trace) {
    return composite(comm, mine, RegionEncoding{CodecId::none, background}, root, trace);
  }

  // The traces this algorithm would produce on `ranks` ranks for a frame as
  // `model` describes it (model.depth: the inputs have depth): the same
  // events in the same order as composite(), with modelled times and sizes
  // (exact sizes when every rank covers the whole viewport with depth > 0).
  // For replay() and auto's choice.
  virtual std::vector<Trace> plan(int ranks, int root, const ScheduleModel& model) const = 0;
};

// What every algorithm is made with: the network and frame auto plans for, and root's depth.
struct CompositorOptions {
  LinkModel link;        // the network auto plans for
  ScheduleModel model;   // the frame auto plans for
  bool rootDepth = true; // root's image carries depth (when the inputs have it); false: the last step sends
                         // colour only, as in the thesis (direct-send, 6 ranks, 1280x1024: 157 -> 118 ms modelled)
};

// serial: every rank sends its regions to root, which composites them in
// rank order.
std::unique_ptr<Compositor> makeSerialCompositor(const CompositorOptions& options = {});

// direct-send: the viewport is cut into N row bands (horizontal stripes,
// heights differing by at most one row; empty when N > height), band i owned
// by rank i. Every rank sends each owner the parts of its regions inside that
// band (to owners r+1, r+2, ... in turn, so that not every rank starts with
// the same one); owners composite in rank order and send their finished band
// to root.
std::unique_ptr<Compositor> makeDirectSendCompositor(const CompositorOptions& options = {});

// binary-swap, for any N: with P the largest power of two <= N, the first
// 2(N-P) ranks fold pairwise first (rank 2i+1 sends its regions to 2i, which
// composites them behind its own), leaving P groups that are contiguous rank
// ranges in rank order. Then log2(P) rounds: in round k, group g pairs with
// g xor 2^k; the pair splits its current rows in two, the group with bit k
// clear keeps the upper half (top rows); each sends the other the half it
// gives up (only the bounding box of its covered pixels) and composites the
// half it keeps, the lower ranks winning ties. Then each group holds 1/P of
// the rows, fully composited, and sends it to root.
std::unique_ptr<Compositor> makeBinarySwapCompositor(const CompositorOptions& options = {});

// radix-k (Peterka et al. 2009), for any N: with N = k_0 k_1 ... k_{r-1},
// r rounds; in round j each rank exchanges with the k_j - 1 ranks whose
// mixed-radix digits (digit 0 the least significant, r = d_0 + k_0 d_1 +
// k_0 k_1 d_2 ...) differ from its own only in digit j. The group cuts its
// current rows into k_j bands (rowBand within them), member d keeping band d;
// each sends every other member that member's band (only the bounding box of
// its covered pixels) and composites the ones it receives, the lower blocks
// winning ties. Then each rank holds 1/N of the rows and sends it to root.
// k = 2 everywhere is binary swap, one round of N direct send. `radices`
// empty: the factorisation radixKFactors chooses for the rank count; given,
// their product must be the rank count (else an error on every rank, before
// any message).
std::unique_ptr<Compositor> makeRadixKCompositor(const CompositorOptions& options = {}, std::vector<int> radices = {});
// The factorisations radix-k chooses from on `ranks` ranks: of every multiset
// of factors >= 2 with product `ranks`, the large factors first and the small
// ones first (all ordered factorisations up to 11 ranks); {} for 1 rank.
std::vector<std::vector<int>> radixKFactorisations(int ranks);
// The one whose plan replays fastest on options.link for options.model (ties
// to fewer rounds, then the lexicographically first). Depends only on its
// arguments, so every rank picks the same.
std::vector<int> radixKFactors(int ranks, int root, const CompositorOptions& options);
// "4x2", "1" for none.
std::string describeRadices(const std::vector<int>& radices);

// The algorithm `auto` runs on `ranks` ranks: the one whose plan() replays
// fastest on options.link (ties to the earlier of serial, direct-send,
// binary-swap, radix-k). Depends only on its arguments, so every rank with the same
// options picks the same one whatever its image.
std::string_view autoChoice(int ranks, int root, const CompositorOptions& options);

// The three algorithms as a frame header names them (its wire value: never
// reuse one), and as the frame loop holds them once the name is parsed.
enum class CompositorId : std::uint8_t { serial = 0, directSend = 1, binarySwap = 2, radixK = 3 };
inline constexpr int compositorCount = 4;
std::unique_ptr<Compositor> makeCompositor(CompositorId id, const CompositorOptions& options = {});
// The algorithm called `name` (not "auto"); an unknown name is an error listing the valid ones.
terrain::Result<CompositorId> parseCompositor(std::string_view name);
// The names makeCompositor knows, in order: serial, direct-send, binary-swap, radix-k, auto.
std::vector<std::string_view> compositorNames();

// An unknown name is an error listing the valid ones.
terrain::Result<std::unique_ptr<Compositor>> makeCompositor(std::string_view name,
                                                            const CompositorOptions& options = {});

} // namespace parallel
