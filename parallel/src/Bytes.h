#pragma once
// Checked reading and writing of native little-endian binary messages.
// ByteReader never reads past its span: a read that does not fit fails and
// leaves the reader failed, so parsers check once per record.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace parallel::detail {

static_assert(std::endian::native == std::endian::little, "parterra's wire formats are little-endian");

class ByteWriter {
public:
  explicit ByteWriter(std::vector<std::byte>& out) : out_(out) {}
  template <typename T> void put(T value) {
    static_assert(std::is_trivially_copyable_v<T>);
    append(&value, sizeof(T));
  }
  void append(const void* data, std::size_t bytes) {
    if (bytes == 0) {
      return;
    }
    const auto* begin = static_cast<const std::byte*>(data);
    out_.insert(out_.end(), begin, begin + bytes);
  }
  void putString(std::string_view s) {
    put(static_cast<std::uint32_t>(s.size()));
    append(s.data(), s.size());
  }

private:
  std::vector<std::byte>& out_;
};

class ByteReader {
public:
  explicit ByteReader(std::span<const std::byte> in) : in_(in) {}
  template <typename T> bool get(T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (remaining() < sizeof(T)) {
      return false;
    }
    std::memcpy(&value, in_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  // The next `bytes` bytes, or an empty span and false when they do not fit.
  bool take(std::size_t bytes, std::span<const std::byte>& out) {
    if (remaining() < bytes) {
      return false;
    }
    out = in_.subspan(at_, bytes);
    at_ += bytes;
    return true;
  }
  bool getString(std::string& s, std::size_t maxLength) {
    std::uint32_t n = 0;
    std::span<const std::byte> chars;
    if (!get(n) || n > maxLength || !take(n, chars)) {
      return false;
    }
    s.assign(reinterpret_cast<const char*>(chars.data()), chars.size());
    return true;
  }
  std::size_t remaining() const { return in_.size() - at_; }
  std::size_t offset() const { return at_; }
  std::span<const std::byte> rest() const { return in_.subspan(at_); }

private:
  std::span<const std::byte> in_;
  std::size_t at_ = 0;
};

// The header parterra's versioned wire formats open with (traces, partial
// images, rank reports): a magic, a version and 16 reserved bits, zero.
struct WireHeader {
  std::uint32_t magic = 0;
  std::uint16_t version = 0;
  std::uint16_t reserved = 0;
  static void put(ByteWriter& out, std::uint32_t magic, std::uint16_t version) {
    out.put(magic);
    out.put(version);
    out.put(std::uint16_t{0});
  }
  // false: the bytes end before the header does.
  bool get(ByteReader& in) { return in.get(magic) && in.get(version) && in.get(reserved); }
  bool is(std::uint32_t expectedMagic, std::uint16_t expectedVersion) const {
    return magic == expectedMagic && version == expectedVersion && reserved == 0;
  }
};

} // namespace parallel::detail
