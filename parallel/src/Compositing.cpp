#include "Compositing.h"

#include "Bytes.h"
#include "Wire.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>

namespace parallel::detail {

using terrain::fail;

namespace {

constexpr float nearest = std::numeric_limits<float>::infinity();
constexpr std::size_t maxStatusMessage = 4096;

std::size_t width(const ScreenRect& r) { return r.empty() ? 0 : std::size_t(r.x1 - r.x0); }
std::size_t area(const ScreenRect& r) { return r.empty() ? 0 : width(r) * std::size_t(r.y1 - r.y0); }

std::string describe(const ScreenRect& r) {
  return "[" + std::to_string(r.x0) + "," + std::to_string(r.x1) + ")x[" + std::to_string(r.y0) + "," +
         std::to_string(r.y1) + ")";
}

// Row y of `region`, from column x on.
std::size_t offset(const ScreenRect& region, int x, int y) {
  return std::size_t(y - region.y0) * width(region) + std::size_t(x - region.x0);
}

template <bool laterLoses> void merge(Accumulator& acc, const PixelRegion& in) {
  const ScreenRect r = intersect(acc.rect, in.rect);
  if (r.empty()) {
    return;
  }
  const std::size_t n = width(r);
  for (int y = r.y0; y < r.y1; ++y) {
    const std::size_t src = offset(in.rect, r.x0, y);
    const std::size_t dst = offset(acc.rect, r.x0, y);
    const std::uint8_t* colour = in.rgba.data() + src * 4;
    std::uint8_t* accColour = acc.rgba.data() + dst * 4;
    float* accDepth = acc.depth.data() + dst;
    if (in.hasDepth()) {
      const float* depth = in.depth.data() + src;
      for (std::size_t x = 0; x < n; ++x) {
        if (laterLoses ? depth[x] >= accDepth[x] : depth[x] > accDepth[x]) {
          accDepth[x] = depth[x];
          std::memcpy(accColour + 4 * x, colour + 4 * x, 4);
        }
      }
    } else if (laterLoses || std::find(accDepth, accDepth + n, nearest) == accDepth + n) {
      // Colour only over a row no colour-only region has covered yet (sort-first
      // strips, always): every pixel takes it, so one copy does the row.
      std::memcpy(accColour, colour, 4 * n);
      std::fill_n(accDepth, n, nearest);
    } else {
      for (std::size_t x = 0; x < n; ++x) {
        if (accDepth[x] < nearest) {
          accDepth[x] = nearest;
          std::memcpy(accColour + 4 * x, colour + 4 * x, 4);
        }
      }
    }
  }
}

} // namespace

LocalInput::LocalInput(const PartialImage& mine, int rank) {
  if (auto checked = checkPartialImage(mine); !checked) {
    status_ = {rank, checked.error()};
    const bool sizeOk = mine.width >= 1 && mine.height >= 1 && mine.width <= maxImageSide &&
                        mine.height <= maxImageSide && (long long)mine.width * mine.height <= maxImagePixels;
    if (sizeOk) {
      empty_.width = mine.width;
      empty_.height = mine.height;
    }
    return;
  }
  mine_ = &mine;
  anyDepth_ = std::any_of(mine.regions.begin(), mine.regions.end(),
                          [](const PixelRegion& r) { return r.hasDepth() && !r.rect.empty(); });
}

ScreenRect rowBand(int w, int h, int n, int i) {
  const auto row = [&](int k) { return int((long long)k * h / n); };
  return {0, row(i), w, row(i + 1)};
}

bool inside(ScreenRect inner, ScreenRect outer) {
  return inner.empty() ||
         (inner.x0 >= outer.x0 && inner.y0 >= outer.y0 && inner.x1 <= outer.x1 && inner.y1 <= outer.y1);
}

Accumulator::Accumulator(ScreenRect r) : rect(r), rgba(area(r) * 4, 0), depth(area(r), 0.0f) {}

void mergeLater(Accumulator& acc, const PixelRegion& in) { merge<false>(acc, in); }
void mergeEarlier(Accumulator& acc, const PixelRegion& in) { merge<true>(acc, in); }

ScreenRect coveredBounds(const Accumulator& acc, ScreenRect within) {
  const ScreenRect r = intersect(acc.rect, within);
  ScreenRect box{r.x1, r.y1, r.x0, r.y0};
  for (int y = r.y0; y < r.y1; ++y) {
    const float* depth = acc.depth.data() + offset(acc.rect, r.x0, y);
    for (int x = r.x0; x < r.x1; ++x) {
      if (depth[x - r.x0] > 0.0f) {
        box = {std::min(box.x0, x), std::min(box.y0, y), std::max(box.x1, x + 1), std::max(box.y1, y + 1)};
      }
    }
  }
  return box.empty() ? ScreenRect{r.x0, r.y0, r.x0, r.y0} : box;
}

PixelRegion extract(const Accumulator& acc, ScreenRect sub) {
  assert(inside(sub, acc.rect));
  PixelRegion out;
  out.rect = sub;
  if (sub.empty()) {
    return out;
  }
  const std::size_t n = width(sub);
  out.rgba.resize(area(sub) * 4);
  out.depth.resize(area(sub));
  for (int y = sub.y0; y < sub.y1; ++y) {
    const std::size_t src = offset(acc.rect, sub.x0, y);
    const std::size_t dst = offset(sub, sub.x0, y);
    std::memcpy(out.rgba.data() + dst * 4, acc.rgba.data() + src * 4, n * 4);
    std::memcpy(out.depth.data() + dst, acc.depth.data() + src, n * sizeof(float));
  }
  return out;
}

namespace {

// Writes the final pixels of acc inside sub to rows of `stride` pixels.
void finishRows(const Accumulator& acc, ScreenRect sub, std::array<std::uint8_t, 4> background, std::uint8_t* rgba,
                float* depth, std::size_t stride) {
  const std::size_t n = width(sub);
  for (int y = sub.y0; y < sub.y1; ++y) {
    const std::size_t src = offset(acc.rect, sub.x0, y);
    const std::size_t dst = std::size_t(y - sub.y0) * stride;
    const float* d0 = acc.depth.data() + src;
    if (depth == nullptr && std::all_of(d0, d0 + n, [](float d) { return d > 0.0f; })) {
      std::memcpy(rgba + dst * 4, acc.rgba.data() + src * 4, 4 * n); // a row covered everywhere (sort-first)
      continue;
    }
    for (std::size_t x = 0; x < n; ++x) {
      const float d = acc.depth[src + x];
      std::memcpy(rgba + (dst + x) * 4, d > 0.0f ? acc.rgba.data() + (src + x) * 4 : background.data(), 4);
      if (depth != nullptr) {
        depth[dst + x] = d > 0.0f && d < nearest ? d : 0.0f; // canonical: -0 and colour-only read 0
      }
    }
  }
}

} // namespace

PixelRegion finish(const Accumulator& acc, ScreenRect sub, std::array<std::uint8_t, 4> background, bool withDepth) {
  assert(inside(sub, acc.rect));
  PixelRegion out;
  out.rect = sub;
  if (sub.empty()) {
    return out;
  }
  out.rgba.resize(area(sub) * 4);
  if (withDepth) {
    out.depth.resize(area(sub));
  }
  finishRows(acc, sub, background, out.rgba.data(), withDepth ? out.depth.data() : nullptr, width(sub));
  return out;
}

void finishInto(terrain::Image& image, const Accumulator& acc, ScreenRect sub, std::array<std::uint8_t, 4> background) {
  const ScreenRect r = intersect(intersect(sub, acc.rect), {0, 0, image.width, image.height});
  if (r.empty()) {
    return;
  }
  const std::size_t at = std::size_t(r.y0) * std::size_t(image.width) + std::size_t(r.x0);
  finishRows(acc, r, background, image.rgba.data() + at * 4, image.depth.empty() ? nullptr : image.depth.data() + at,
             std::size_t(image.width));
}

PixelRegion clip(const PixelRegion& region, ScreenRect sub) {
  const ScreenRect r = intersect(region.rect, sub);
  PixelRegion out;
  out.rect = r;
  if (r.empty()) {
    return out;
  }
  const std::size_t n = width(r);
  out.rgba.resize(area(r) * 4);
  if (region.hasDepth()) {
    out.depth.resize(area(r));
  }
  for (int y = r.y0; y < r.y1; ++y) {
    const std::size_t src = offset(region.rect, r.x0, y);
    const std::size_t dst = offset(r, r.x0, y);
    std::memcpy(out.rgba.data() + dst * 4, region.rgba.data() + src * 4, n * 4);
    if (region.hasDepth()) {
      std::memcpy(out.depth.data() + dst, region.depth.data() + src, n * sizeof(float));
    }
  }
  return out;
}

terrain::Image blankImage(int w, int h, bool withDepth) {
  terrain::Image image;
  image.width = w;
  image.height = h;
  image.rgba.assign(image.pixels() * 4, 0);
  if (withDepth) {
    image.depth.assign(image.pixels(), 0.0f);
  }
  return image;
}

terrain::Image backgroundImage(int w, int h, bool withDepth, std::array<std::uint8_t, 4> background) {
  terrain::Image image = blankImage(w, h, withDepth);
  for (std::size_t i = 0; i < image.pixels(); ++i) {
    std::memcpy(image.rgba.data() + i * 4, background.data(), 4);
  }
  return image;
}

void assembleInto(terrain::Image& image, const PixelRegion& region, bool anyDepth) {
  if (anyDepth && image.depth.empty()) {
    image.depth.assign(image.pixels(), 0.0f);
  }
  const ScreenRect r = intersect(region.rect, {0, 0, image.width, image.height});
  if (r.empty()) {
    return;
  }
  const std::size_t n = width(r);
  const ScreenRect whole{0, 0, image.width, image.height};
  const bool withDepth = region.hasDepth() && !image.depth.empty();
  for (int y = r.y0; y < r.y1; ++y) {
    const std::size_t src = offset(region.rect, r.x0, y);
    const std::size_t dst = offset(whole, r.x0, y);
    std::memcpy(image.rgba.data() + dst * 4, region.rgba.data() + src * 4, n * 4);
    if (withDepth) {
      std::memcpy(image.depth.data() + dst, region.depth.data() + src, n * sizeof(float));
    }
  }
}

Status checkInsideArea(const PartialImage& got, ScreenRect area, int from, std::string_view what) {
  for (const PixelRegion& r : got.regions) {
    if (!inside(r.rect, area)) {
      return {from, "rank " + std::to_string(from) + " sent " + std::string(what) + " pixels at " + describe(r.rect) +
                        ", outside " + describe(area)};
    }
  }
  return {};
}

Status checkPiece(const PartialImage& got, ScreenRect expected, int from) {
  const bool ok = got.regions.empty() || (got.regions.size() == 1 && inside(got.regions[0].rect, expected));
  if (!ok) {
    return {from, "rank " + std::to_string(from) + " sent " + std::to_string(got.regions.size()) +
                      " regions for its finished piece " + describe(expected)};
  }
  return {};
}

void TimedComm::post(int to, int tag, std::vector<std::byte> bytes) {
  const auto n = std::int64_t(bytes.size());
  const double start = wallMs();
  comm_.post(to, tag, std::move(bytes));
  trace_.send(to, tag, n, wallMs() - start);
}

std::vector<std::byte> TimedComm::receive(int from, int tag) {
  const double start = wallMs();
  auto bytes = comm_.receive(from, tag);
  trace_.receive(from, tag, std::int64_t(bytes.size()), wallMs() - start);
  return bytes;
}

std::vector<std::byte> TimedComm::encode(const Status& status, bool anyDepth, const PartialImage& image) {
  std::vector<std::byte> bytes = encodeContribution(status, anyDepth, image, encoding_);
  std::int64_t raw =
      contributionHeaderBytes + std::int64_t(std::min(status.message.size(), maxStatusMessage)) + imageHeaderBytes;
  for (const PixelRegion& r : image.regions) {
    raw += regionHeaderBytes + std::int64_t(rawBytes(r));
  }
  trace_.messageBytesRaw += raw;
  trace_.messageBytesCoded += std::int64_t(bytes.size());
  return bytes;
}

void TimedComm::flush() {
  const double start = wallMs();
  comm_.flush();
  trace_.flush(wallMs() - start);
}

std::vector<std::byte> encodeContribution(const Status& status, bool anyDepth, const PartialImage& image,
                                          const RegionEncoding& encoding) {
  const std::string_view message = std::string_view(status.message).substr(0, maxStatusMessage);
  std::vector<std::byte> bytes;
  ByteWriter out(bytes);
  out.put(contributionMagic);
  out.put(std::int32_t{status.ok() ? -1 : status.rank});
  out.put(std::uint8_t{anyDepth ? std::uint8_t{1} : std::uint8_t{0}});
  out.put(std::uint8_t{0});
  out.put(std::uint16_t{0});
  out.putString(message);
  appendBytes(image, bytes, encoding);
  return bytes;
}

terrain::Result<Contribution> parseContribution(std::span<const std::byte> bytes) {
  ByteReader in(bytes);
  std::uint32_t magic = 0;
  std::int32_t rank = 0;
  std::uint8_t anyDepth = 0;
  std::uint8_t pad8 = 0;
  std::uint16_t pad16 = 0;
  Contribution c;
  if (!in.get(magic) || !in.get(rank) || !in.get(anyDepth) || !in.get(pad8) || !in.get(pad16) ||
      !in.getString(c.status.message, maxStatusMessage)) {
    return fail("compositing message of " + std::to_string(bytes.size()) + " bytes is shorter than its header");
  }
  if (magic != contributionMagic || rank < -1 || anyDepth > 1 || pad8 != 0 || pad16 != 0 ||
      (rank == -1) != c.status.message.empty()) {
    return fail("not a compositing message (bad header)");
  }
  c.status.rank = rank;
  c.anyDepth = anyDepth == 1;
  auto image = parsePartialImage(in.rest());
  if (!image) {
    return fail(image.error());
  }
  c.image = std::move(image).value();
  return c;
}

void postContribution(TimedComm& comm, int to, int tag, const Status& status, bool anyDepth,
                      const PartialImage& image) {
  auto bytes = comm.cpu(stage::compress, [&] { return comm.encode(status, anyDepth, image); });
  comm.post(to, tag, std::move(bytes));
}

Contribution receiveContribution(TimedComm& comm, int from, int tag, int w, int h) {
  const auto bytes = comm.receive(from, tag);
  auto parsed = comm.cpu(stage::decompress, [&] { return parseContribution(bytes); });
  const std::string who = "rank " + std::to_string(from);
  if (!parsed) {
    Contribution bad;
    bad.status = {from, who + ": " + parsed.error()};
    return bad;
  }
  Contribution c = std::move(parsed).value();
  if (c.image.width != w || c.image.height != h) {
    Status mismatch{from, who + " composites a " + std::to_string(c.image.width) + "x" +
                              std::to_string(c.image.height) + " image, rank " + std::to_string(comm.rank()) + " a " +
                              std::to_string(w) + "x" + std::to_string(h) + " one"};
    c.image.regions.clear();
    c.status.keepFirst(mismatch);
  }
  return c;
}

terrain::Result<void> checkRoot(int root, int ranks) {
  if (root < 0 || root >= ranks) {
    return fail("compositing root " + std::to_string(root) + " is not one of the " + std::to_string(ranks) + " ranks");
  }
  return {};
}

terrain::Result<terrain::Image> rootResult(const Status& status, terrain::Image image) {
  if (!status.ok()) {
    return fail("compositing failed: rank " + std::to_string(status.rank) + ": " + status.message);
  }
  return image;
}

terrain::Result<terrain::Image> nonRootResult(const Status& mine) {
  if (!mine.ok()) {
    return fail("compositing input of rank " + std::to_string(mine.rank) + ": " + mine.message);
  }
  return terrain::Image{};
}

terrain::Result<terrain::Image> deliverPieces(TimedComm& net, const Held& held, const LocalInput& local, int root,
                                              bool rootDepth, const std::vector<ExpectedPiece>& pieces, int tag) {
  const std::array<std::uint8_t, 4> background = net.encoding().background;
  const int w = local.width();
  const int h = local.height();
  const bool withDepth = held.anyDepth && rootDepth;
  if (net.rank() != root) {
    auto out = net.cpu(stage::composite, [&] {
      PartialImage finished{w, h, {}};
      // Only the bounding box of what was drawn in the area: root has the background.
      if (held.acc != nullptr) {
        if (const ScreenRect covered = coveredBounds(*held.acc, held.area); !covered.empty()) {
          finished.regions.push_back(finish(*held.acc, covered, background, withDepth));
        }
      }
      return finished;
    });
    postContribution(net, root, tag, held.status, held.anyDepth, out);
    net.flush();
    return nonRootResult(local.status());
  }
  Status status = held.status;
  auto image = net.cpu(stage::assemble, [&] {
    terrain::Image out = backgroundImage(w, h, withDepth, background);
    if (held.acc != nullptr) {
      finishInto(out, *held.acc, held.area, background);
    }
    return out;
  });
  for (const ExpectedPiece& piece : pieces) {
    if (piece.from == root) {
      continue;
    }
    const Contribution c = receiveContribution(net, piece.from, tag, w, h);
    status.keepFirst(checkPiece(c.image, piece.area, piece.from));
    status.keepFirst(c.status);
    net.cpu(stage::assemble, [&] {
      for (const PixelRegion& r : c.image.regions) {
        assembleInto(image, r, c.anyDepth && rootDepth);
      }
    });
  }
  net.flush();
  return rootResult(status, std::move(image));
}

Planner::Planner(int ranks, const ScheduleModel& model) : model_(model), traces_(std::size_t(std::max(ranks, 0))) {
  for (std::size_t r = 0; r < traces_.size(); ++r) {
    traces_[r].rank = int(r);
  }
}

std::int64_t Planner::messageBytes(double pixels, bool withDepth) {
  const auto n = std::int64_t(std::llround(std::max(pixels, 0.0)));
  const std::int64_t header = contributionHeaderBytes + imageHeaderBytes;
  return n == 0 ? header : header + regionHeaderBytes + n * (withDepth ? 8 : 4);
}

std::int64_t Planner::codedBytes(std::int64_t bytes) const {
  return model_.codecRatio > 0 && model_.codecRatio != 1.0
             ? std::max<std::int64_t>(1, std::llround(double(bytes) / model_.codecRatio))
             : bytes;
}

double Planner::codingMs(double msPerMB, std::int64_t bytes) const {
  return msPerMB >= 0 ? msPerMB * 1e-6 * double(bytes) : 1e-6 * model_.copyNsPerByte * double(bytes);
}

void Planner::send(int from, int to, int tag, std::int64_t bytes) {
  traces_[std::size_t(from)].compute(stage::compress, codingMs(model_.encodeMsPerMB, bytes));
  traces_[std::size_t(from)].send(to, tag, codedBytes(bytes), 0.0);
}

void Planner::receive(int at, int from, int tag, std::int64_t bytes) {
  traces_[std::size_t(at)].receive(from, tag, codedBytes(bytes), 0.0);
  traces_[std::size_t(at)].compute(stage::decompress, codingMs(model_.decodeMsPerMB, bytes));
}

void Planner::clear(int at, double pixels) {
  traces_[std::size_t(at)].compute(stage::composite, 1e-6 * model_.copyNsPerByte * pixels * 8);
}

void Planner::composite(int at, double pixels, double clearedPixels) {
  traces_[std::size_t(at)].compute(
      stage::composite, 1e-6 * (model_.compositeNsPerPixel * pixels + model_.copyNsPerByte * clearedPixels * 8));
}

void Planner::assemble(int at, double framePixels, double copiedPixels, bool withDepth) {
  const double rate = model_.assembleNsPerByte >= 0 ? model_.assembleNsPerByte : model_.copyNsPerByte;
  const double bytesPerPixel = withDepth ? 8 : 4;
  traces_[std::size_t(at)].compute(stage::assemble,
                                   1e-6 * bytesPerPixel * (rate * framePixels + model_.copyNsPerByte * copiedPixels));
}

void Planner::flush(int at) { traces_[std::size_t(at)].flush(0.0); }

void Planner::sendPiece(int at, int root, int tag, double pixels, bool withDepth) {
  composite(at, pixels);
  send(at, root, tag, messageBytes(pixels, withDepth));
  flush(at);
}

void Planner::assemblePieces(int root, double framePixels, const std::vector<Piece>& pieces, int tag, bool withDepth) {
  assemble(root, framePixels, 0, withDepth);
  for (const Piece& piece : pieces) {
    if (piece.from != root) {
      receive(root, piece.from, tag, messageBytes(piece.pixels, withDepth));
      assemble(root, 0, piece.pixels, withDepth);
    }
  }
  flush(root);
}

} // namespace parallel::detail
