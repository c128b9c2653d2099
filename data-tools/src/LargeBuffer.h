#pragma once
// LargeBuffer<T>: a growable array of trivial values for the tiler's big
// rasters. Unlike std::vector it does not zero what it allocates (every
// sample is written before it is read), keeps its capacity across resizes,
// and asks the kernel for transparent huge pages: on this VM first-touch page
// faults of 4 KiB pages cost more than tiling the samples.

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <new>
#include <sys/mman.h>
#include <type_traits>

namespace datatools {

template <typename T> class LargeBuffer {
  static_assert(std::is_trivially_copyable_v<T>);

public:
  LargeBuffer() = default;
  LargeBuffer(const LargeBuffer& o) {
    resize(o.size_);
    std::memcpy(data_, o.data_, o.size_ * sizeof(T));
  }
  LargeBuffer& operator=(const LargeBuffer& o) {
    if (this != &o) {
      resize(o.size_);
      std::memcpy(data_, o.data_, o.size_ * sizeof(T));
    }
    return *this;
  }
  LargeBuffer(LargeBuffer&& o) noexcept : data_(o.data_), size_(o.size_), capacity_(o.capacity_) {
    o.data_ = nullptr;
    o.size_ = o.capacity_ = 0;
  }
  LargeBuffer& operator=(LargeBuffer&& o) noexcept {
    std::swap(data_, o.data_);
    std::swap(size_, o.size_);
    std::swap(capacity_, o.capacity_);
    return *this;
  }
  ~LargeBuffer() { std::free(data_); }

  // New elements are uninitialised.
  void resize(std::size_t n) {
    if (n > capacity_) {
      constexpr std::size_t kHuge = std::size_t{2} << 20;
      // Small buffers (a block root tile) stay exact: rounding them up to a
      // huge page would multiply the memory of the many that are kept.
      const bool huge = n * sizeof(T) >= 4 * kHuge;
      const std::size_t bytes = huge ? (n * sizeof(T) + kHuge - 1) / kHuge * kHuge : n * sizeof(T);
      void* p = huge ? std::aligned_alloc(kHuge, bytes) : std::malloc(bytes);
      if (p == nullptr) {
        throw std::bad_alloc();
      }
      if (huge) {
        ::madvise(p, bytes, MADV_HUGEPAGE); // a hint: ignored where THP is off
      }
      if (size_ > 0) {
        std::memcpy(p, data_, size_ * sizeof(T));
      }
      std::free(data_);
      data_ = static_cast<T*>(p);
      capacity_ = bytes / sizeof(T);
    }
    size_ = n;
  }
  void assign(std::size_t n, T value) {
    resize(n);
    std::fill_n(data_, n, value);
  }

  T* data() { return data_; }
  const T* data() const { return data_; }
  std::size_t size() const { return size_; }
  T& operator[](std::size_t i) { return data_[i]; }
  const T& operator[](std::size_t i) const { return data_[i]; }
  T* begin() { return data_; }
  T* end() { return data_ + size_; }
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }

private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

} // namespace datatools
