#include <datatools/StoreWriter.h>

#include <terrain/Process.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <unistd.h>

namespace datatools {

namespace fs = std::filesystem;
using terrain::fail;
using terrain::Result;

namespace {

Result<void> writeFileSynced(const std::string& path, const void* data, std::size_t bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return fail(path + ": cannot create (" + std::strerror(errno) + ")");
  }
  const auto* p = static_cast<const char*>(data);
  std::size_t done = 0;
  while (done < bytes) {
    const ssize_t n = ::write(fd, p + done, bytes - done);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      return fail(path + ": write failed (" + why + ")");
    }
    done += static_cast<std::size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced) {
    return fail(path + ": fsync failed (" + std::strerror(errno) + ")");
  }
  return {};
}

} // namespace

StoreWriter::StoreWriter(terrain::OutputLock lock, std::string storePath, std::string tempPath, bool replace,
                         std::FILE* pack)
    : lock_(std::move(lock)), storePath_(std::move(storePath)), tempPath_(std::move(tempPath)), replace_(replace),
      pack_(pack) {}

StoreWriter::StoreWriter(StoreWriter&& o) noexcept
    : lock_(std::move(o.lock_)), storePath_(std::move(o.storePath_)), tempPath_(std::move(o.tempPath_)),
      replace_(o.replace_), pack_(o.pack_), packBytes_(o.packBytes_), entries_(std::move(o.entries_)), done_(o.done_) {
  o.pack_ = nullptr;
  o.done_ = true;
}

StoreWriter::~StoreWriter() { abandon(); }

void StoreWriter::abandon() {
  if (!tempPath_.empty()) {
    terrain::forgetPartial(tempPath_);
  }
  if (pack_ != nullptr) {
    std::fclose(pack_);
    pack_ = nullptr;
  }
  if (!done_) {
    std::error_code ec;
    fs::remove_all(tempPath_, ec);
    done_ = true;
  }
}

Result<StoreWriter> StoreWriter::create(const std::string& storePath, bool replace) {
  std::error_code ec;
  if (storePath.empty()) {
    return fail("no output store path given");
  }
  if (fs::exists(storePath, ec) && !replace) {
    return fail(storePath + ": already exists (use --force to replace it)");
  }
  if (fs::exists(storePath, ec) && !fs::is_directory(storePath, ec)) {
    return fail(storePath + ": exists and is not a store directory; not replacing it");
  }
  if (fs::exists(storePath, ec) && !fs::exists(fs::path(storePath) / terrain::kManifestFile, ec) &&
      !fs::is_empty(storePath, ec)) {
    return fail(storePath + ": exists and is not a tile store (no " + terrain::kManifestFile + "); not replacing it");
  }
  const fs::path parent = fs::absolute(storePath).parent_path();
  if (!fs::is_directory(parent, ec)) {
    return fail(storePath + ": cannot be created: its parent " + parent.string() + " " +
                terrain::pathKind(parent.string()) + " (expected a directory)");
  }
  std::string temp = fs::absolute(storePath).lexically_normal().string();
  while (!temp.empty() && temp.back() == '/') {
    temp.pop_back();
  }
  // One build into a store at a time: its lock beside it, before anything is made.
  const fs::path named(temp);
  auto lock = terrain::OutputLock::acquire((named.parent_path() / ("." + named.filename().string() + ".lock")).string(),
                                           storePath);
  if (!lock) {
    return fail(lock.error());
  }
  temp += ".partial-" + std::to_string(::getpid());
  for (const std::string& stale : terrain::removeStalePartials(storePath)) {
    std::fprintf(stderr, "note: removed %s, left by an earlier build whose process is gone\n", stale.c_str());
  }
  fs::remove_all(temp, ec);
  if (!fs::create_directory(temp, ec)) {
    return fail(temp + ": cannot create temporary store directory (" + ec.message() + ")");
  }
  const std::string packPath = temp + "/" + terrain::kPackFile;
  std::FILE* pack = std::fopen(packPath.c_str(), "wb");
  if (pack == nullptr) {
    const std::string why = std::strerror(errno);
    fs::remove(temp, ec); // empty: rmdir needs no descriptor, where remove_all would open one (ulimit -n)
    return fail(packPath + ": cannot create (" + why + ")");
  }
  terrain::registerPartial(temp); // removed if the process is interrupted (removePartialsOnSignal)
  StoreWriter w(std::move(*lock), storePath, temp, replace, pack);
  const auto header = terrain::packHeader();
  if (std::fwrite(header.data(), 1, header.size(), pack) != header.size()) {
    return fail(packPath + ": write failed (" + std::strerror(errno) + ")");
  }
  w.packBytes_ = header.size();
  return w;
}

Result<void> StoreWriter::append(terrain::TileEntry entry, const std::vector<std::uint8_t>& payload) {
  entry.offset = packBytes_;
  entry.storedBytes = static_cast<std::uint32_t>(payload.size());
  if (std::fwrite(payload.data(), 1, payload.size(), pack_) != payload.size()) {
    return fail(tempPath_ + "/" + terrain::kPackFile + ": write failed at byte " + std::to_string(packBytes_) + " (" +
                std::strerror(errno) + ")");
  }
  packBytes_ += payload.size();
  entries_.push_back(entry);
  return {};
}

Result<void> StoreWriter::finish(const terrain::Manifest& manifest) {
  const std::string packPath = tempPath_ + "/" + terrain::kPackFile;
  if (std::fflush(pack_) != 0 || ::fsync(::fileno(pack_)) != 0) {
    return fail(packPath + ": flush failed (" + std::strerror(errno) + ")");
  }
  std::fclose(pack_);
  pack_ = nullptr;
  std::vector<std::uint8_t> index;
  terrain::encodeIndex(entries_, index);
  if (auto r = writeFileSynced(tempPath_ + "/" + terrain::kIndexFile, index.data(), index.size()); !r) {
    return r;
  }
  const std::string json = terrain::manifestToJson(manifest);
  if (auto r = writeFileSynced(tempPath_ + "/" + terrain::kManifestFile, json.data(), json.size()); !r) {
    return r;
  }
  std::error_code ec;
  if (fs::exists(storePath_, ec)) {
    if (!replace_) {
      return fail(storePath_ + ": appeared while tiling; not replacing it (use --force)");
    }
    // Swap in one step: at every moment the path holds a whole store.
    if (::renameat2(AT_FDCWD, tempPath_.c_str(), AT_FDCWD, storePath_.c_str(), RENAME_EXCHANGE) != 0) {
      return fail(storePath_ + ": cannot swap the finished store into place (" + std::strerror(errno) + ")");
    }
    fs::remove_all(tempPath_, ec); // now the old store
  } else if (::renameat2(AT_FDCWD, tempPath_.c_str(), AT_FDCWD, storePath_.c_str(), RENAME_NOREPLACE) != 0) {
    return fail(storePath_ + ": cannot rename the finished store into place (" + std::strerror(errno) + ")");
  }
  done_ = true;
  // Make the rename itself durable.
  const std::string parent = fs::absolute(storePath_).parent_path().string();
  const int dir = ::open(parent.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
  return {};
}

} // namespace datatools
