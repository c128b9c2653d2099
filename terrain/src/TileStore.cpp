#include <terrain/Process.h>
#include <terrain/StoreValidator.h>
#include <terrain/TileCodec.h>
#include <terrain/TileStore.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace terrain {

struct TileStore::State {
  std::string path;
  Manifest manifest;
  TileGrid grid;
  std::vector<TileEntry> entries;
  std::vector<std::vector<int>> lookup; // per level, tilesX*tilesY entry indices or -1
  int fd = -1;
  std::uint64_t packBytes = 0;

  ~State() {
    if (fd >= 0) {
      ::close(fd);
    }
  }
  std::string where(const TileKey& k) const { return "store " + path + ", tile " + k.str(); }
};

TileStore::TileStore(std::unique_ptr<State> state) : state_(std::move(state)) {}
TileStore::TileStore(TileStore&&) noexcept = default;
TileStore& TileStore::operator=(TileStore&&) noexcept = default;
TileStore::~TileStore() = default;

Result<TileStore> TileStore::open(const std::string& directory) {
  auto s = std::make_unique<State>();
  s->path = directory;
  struct stat st {};
  if (::stat(directory.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return fail(directory + ": not a tile store: " + pathKind(directory) +
                ", expected a store directory (parterra-tile build writes one)");
  }
  // The validator reads every byte that open() trusts: types, sizes, the
  // manifest against its grid and each entry against the grid.
  auto manifest = readManifest(directory);
  if (!manifest) {
    return fail(manifest.error());
  }
  s->manifest = std::move(*manifest);
  s->grid = s->manifest.grid();
  auto entries = readIndex(directory, s->manifest);
  if (!entries) {
    return fail(entries.error());
  }
  s->entries = std::move(*entries);

  const std::string indexPath = directory + "/" + kIndexFile;
  s->lookup.resize(s->grid.levels);
  for (int l = 0; l < s->grid.levels; ++l) {
    s->lookup[l].assign(std::size_t(s->grid.tilesX(l)) * s->grid.tilesY(l), -1);
  }
  for (std::size_t i = 0; i < s->entries.size(); ++i) {
    const TileEntry& e = s->entries[i];
    int& slot = s->lookup[e.key.level][std::size_t(e.key.y) * s->grid.tilesX(e.key.level) + e.key.x];
    if (slot >= 0) {
      return fail(indexPath + ": entry " + std::to_string(i) + " (tile " + e.key.str() + ") duplicates entry " +
                  std::to_string(slot));
    }
    slot = static_cast<int>(i);
  }

  const std::string packPath = directory + "/" + kPackFile;
  // O_NONBLOCK: a FIFO in the pack's place opens without waiting for a
  // writer and is refused below (on a regular file the flag does nothing).
  s->fd = ::open(packPath.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (s->fd < 0) {
    return fail("store " + directory + ": " + packPath + ": cannot open (" + std::strerror(errno) + ")");
  }
  if (::fstat(s->fd, &st) != 0) {
    return fail(packPath + ": cannot stat (" + std::strerror(errno) + ")");
  }
  if (!S_ISREG(st.st_mode)) {
    return fail(packPath + ": not a regular file");
  }
  s->packBytes = static_cast<std::uint64_t>(st.st_size);
  std::array<char, kPackHeaderBytes> header{};
  if (::pread(s->fd, header.data(), header.size(), 0) != static_cast<ssize_t>(header.size()) ||
      std::memcmp(header.data(), kPackMagic.data(), kPackMagic.size()) != 0) {
    return fail(packPath + ": not a parterra tile pack (bad magic or shorter than its header)");
  }
  const auto* h = reinterpret_cast<const unsigned char*>(header.data()) + 8;
  const std::uint32_t version = h[0] | (h[1] << 8) | (h[2] << 16) | (std::uint32_t(h[3]) << 24);
  if (!readableVersion(version)) {
    return fail(unreadableVersion(packPath + ": pack", version));
  }
  return TileStore(std::move(s));
}

const std::string& TileStore::path() const { return state_->path; }
const Manifest& TileStore::manifest() const { return state_->manifest; }
const TileGrid& TileStore::grid() const { return state_->grid; }
const std::vector<TileEntry>& TileStore::entries() const { return state_->entries; }
std::uint64_t TileStore::packBytes() const { return state_->packBytes; }

const TileEntry* TileStore::find(const TileKey& key) const {
  if (!state_->grid.contains(key)) {
    return nullptr;
  }
  const int i = state_->lookup[key.level][std::size_t(key.y) * state_->grid.tilesX(key.level) + key.x];
  return i < 0 ? nullptr : &state_->entries[i];
}

Result<std::vector<std::uint8_t>> TileStore::readPayload(const TileEntry& e, Cache cache) const {
  const std::string where = state_->where(e.key);
  // Written so that no sum wraps, whatever the entry holds.
  if (e.offset < kPackHeaderBytes || e.offset > state_->packBytes || e.storedBytes > state_->packBytes - e.offset) {
    return fail(where + ": bytes " + std::to_string(e.offset) + ".." + std::to_string(e.offset + e.storedBytes) +
                " lie outside the pack of " + std::to_string(state_->packBytes) + " bytes (truncated pack)");
  }
  std::vector<std::uint8_t> bytes(e.storedBytes);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t got =
        ::pread(state_->fd, bytes.data() + done, bytes.size() - done, static_cast<off_t>(e.offset + done));
    if (got < 0 && errno == EINTR) {
      continue;
    }
    if (got <= 0) {
      return fail(where + ": read failed at byte " + std::to_string(e.offset + done) + " (" +
                  (got < 0 ? std::strerror(errno) : "unexpected end of pack") + ")");
    }
    done += static_cast<std::size_t>(got);
  }
  if (cache == Cache::Drop) {
    ::posix_fadvise(state_->fd, static_cast<off_t>(e.offset), static_cast<off_t>(e.storedBytes), POSIX_FADV_DONTNEED);
  }
  return bytes;
}

Result<Tile> TileStore::read(const TileKey& key, Cache cache) const {
  const TileGrid& g = state_->grid;
  if (!g.contains(key)) {
    std::string range = key.level >= 0 && key.level < g.levels
                            ? "level " + std::to_string(key.level) + " has " + std::to_string(g.tilesX(key.level)) +
                                  "x" + std::to_string(g.tilesY(key.level)) + " tiles"
                            : "the store has levels 0.." + std::to_string(g.levels - 1);
    return fail(state_->where(key) + ": index out of range (" + range + ")");
  }
  const TileEntry* e = find(key);
  if (e == nullptr) {
    return fail(state_->where(key) + ": missing from the index");
  }
  auto payload = readPayload(*e, cache);
  if (!payload) {
    return fail(payload.error());
  }
  return decode(*e, payload->data(), payload->size());
}

Result<Tile> TileStore::decode(const TileEntry& e, const std::uint8_t* payload, std::size_t size) const {
  const TileGrid& g = state_->grid;
  Tile tile;
  tile.key = e.key;
  tile.size = g.tileSize + 1;
  tile.validX = g.validX(e.key);
  tile.validY = g.validY(e.key);
  auto raw = decodeTile(payload, size, tile.size, tile.size, state_->manifest.sampleType, e.codec, e.checksum,
                        state_->where(e.key));
  if (!raw) {
    return fail(raw.error());
  }
  tile.raw = std::move(*raw);
  return tile;
}

std::vector<Result<Tile>> TileStore::readRun(const std::vector<const TileEntry*>& run, Cache cache) const {
  std::vector<Result<Tile>> tiles;
  if (run.empty()) {
    return tiles;
  }
  // One read of the whole run as a pseudo-entry (readPayload checks it against
  // the pack), when the entries come in pack order and the span fits an entry.
  bool inOrder = true;
  for (std::size_t i = 1; i < run.size(); ++i) {
    inOrder = inOrder && run[i]->offset >= run[i - 1]->offset + run[i - 1]->storedBytes;
  }
  TileEntry span = *run.front();
  const std::uint64_t spanBytes = run.back()->offset + run.back()->storedBytes - span.offset;
  Result<std::vector<std::uint8_t>> payload = fail("not read as one span");
  if (inOrder && spanBytes <= 0xFFFFFFFFull) {
    span.storedBytes = static_cast<std::uint32_t>(spanBytes);
    payload = readPayload(span, cache);
  }
  for (const TileEntry* e : run) {
    // Otherwise (out of order, too long, or a span that cannot be read: a
    // truncated pack, an I/O error in bytes between the wanted tiles) each
    // tile on its own, so only a bad one fails.
    tiles.push_back(payload ? decode(*e, payload->data() + (e->offset - span.offset), e->storedBytes)
                            : read(e->key, cache));
  }
  return tiles;
}

double Tile::rawSurfaceAt(double fx, double fy) const {
  const int cx = std::clamp(int(fx), 0, std::max(validX - 2, 0)), cy = std::clamp(int(fy), 0, std::max(validY - 2, 0));
  const double u = std::clamp(fx - cx, 0.0, 1.0), v = std::clamp(fy - cy, 0.0, 1.0);
  const int cx1 = std::min(cx + 1, validX - 1), cy1 = std::min(cy + 1, validY - 1);
  const double a = rawAt(cx, cy), b = rawAt(cx1, cy), c = rawAt(cx, cy1), d = rawAt(cx1, cy1);
  // The upper-right triangle (u >= v) is a, b, d; the lower-left a, c, d.
  return u >= v ? a + u * (b - a) + v * (d - b) : a + v * (c - a) + u * (d - c);
}

Result<double> TileStore::heightAt(double col, double row) const {
  const TileGrid& g = grid();
  if (!(col >= 0 && row >= 0 && col <= g.width - 1 && row <= g.height - 1)) {
    return fail(path() + ": sample (" + std::to_string(col) + ", " + std::to_string(row) + ") is outside the store (" +
                std::to_string(g.width) + " x " + std::to_string(g.height) + " samples)");
  }
  const int level = g.leafLevel();
  const int tx = std::min(int(col) / g.tileSize, g.tilesX(level) - 1),
            ty = std::min(int(row) / g.tileSize, g.tilesY(level) - 1);
  auto tile = read(TileKey{level, tx, ty});
  if (!tile) {
    return fail(tile.error());
  }
  const double raw = tile->rawSurfaceAt(col - double(tx) * g.tileSize, row - double(ty) * g.tileSize);
  return raw * manifest().heightScale + manifest().heightOffset;
}

Result<std::shared_ptr<const Tile>> RecentTiles::get(const TileKey& key) {
  const auto kept =
      std::find_if(recent_.begin(), recent_.end(), [&](const std::shared_ptr<const Tile>& t) { return t->key == key; });
  if (kept != recent_.end()) {
    std::rotate(recent_.begin(), kept, kept + 1);
    return recent_.front();
  }
  auto tile = store_.read(key);
  if (!tile) {
    return fail(tile.error());
  }
  ++reads_;
  recent_.insert(recent_.begin(), std::make_shared<const Tile>(std::move(*tile)));
  if (recent_.size() > capacity_) {
    recent_.pop_back();
  }
  return recent_.front();
}

} // namespace terrain
