#pragma once
// StoreWriter: writes a tile store atomically. Everything goes into a
// temporary sibling directory "<store>.partial-<pid>"; finish() writes the
// index and, last, the manifest, syncs, and renames the directory into place:
// with renameat2(RENAME_NOREPLACE), or, replacing an existing store
// (`replace`), with RENAME_EXCHANGE, so the path always holds a whole store.
// A writer destroyed before finish() removes its temporary directory. A
// killed run leaves at most a "*.partial-*" directory: without a manifest
// (no reader opens it) unless it was killed in the instant between the
// manifest and the rename, when it is a complete store under that name.
// While it lives the writer holds a lock on the store's path (the file
// ".<store>.lock" beside it, terrain::OutputLock): a second build into the
// same store is refused, naming the first.
// Not thread-safe: one thread appends.

#include <terrain/Process.h>
#include <terrain/Result.h>
#include <terrain/StoreFormat.h>

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace datatools {

class StoreWriter {
public:
  static terrain::Result<StoreWriter> create(const std::string& storePath, bool replace);
  StoreWriter(StoreWriter&&) noexcept;
  StoreWriter& operator=(StoreWriter&&) = delete;
  StoreWriter(const StoreWriter&) = delete;
  ~StoreWriter();

  // Appends one tile payload; fills entry.offset and entry.storedBytes.
  terrain::Result<void> append(terrain::TileEntry entry, const std::vector<std::uint8_t>& payload);
  const std::vector<terrain::TileEntry>& entries() const { return entries_; }
  std::uint64_t packBytes() const { return packBytes_; }
  terrain::Result<void> finish(const terrain::Manifest& manifest);

private:
  StoreWriter(terrain::OutputLock lock, std::string storePath, std::string tempPath, bool replace, std::FILE* pack);
  void abandon();

  std::optional<terrain::OutputLock> lock_; // first: released last
  std::string storePath_;
  std::string tempPath_;
  bool replace_ = false;
  std::FILE* pack_ = nullptr;
  std::uint64_t packBytes_ = 0;
  std::vector<terrain::TileEntry> entries_;
  bool done_ = false;
};

} // namespace datatools
