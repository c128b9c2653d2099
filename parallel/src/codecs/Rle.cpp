#include "Rle.h"

#include <bit>
#include <cstring>
#include <string>

namespace parallel::codecs {

using terrain::fail;

namespace {

// Elements of S bytes: S = 1 (planes) or 8 (pixel pairs).
template <std::size_t S> using Element = std::conditional_t<S == 1, std::uint8_t, std::uint64_t>;

template <std::size_t S> Element<S> load(const std::uint8_t* p) {
  Element<S> e;
  std::memcpy(&e, p, S);
  return e;
}

// A repeat token costs a header and one element: worth it from 3 bytes, or 2 words.
template <std::size_t S> constexpr std::size_t minRun = S == 1 ? 3 : 2;

// Most bytes a stream of n elements takes: every element once, and a header
// per token; headers of a count c take at most 1 + c / 32 bytes, repeats
// cover minRun elements or more, and literals lie between repeats.
template <std::size_t S> std::size_t bound(std::size_t n) { return n * S + 2 * n / minRun<S> + n / 32 + 16; }

std::uint8_t* putHeader(std::uint8_t* p, std::size_t count, bool repeat) {
  std::uint64_t v = (std::uint64_t(count - 1) << 1) | (repeat ? 1U : 0U);
  while (v >= 0x80) {
    *p++ = std::uint8_t(v | 0x80);
    v >>= 7;
  }
  *p++ = std::uint8_t(v);
  return p;
}

// The end of the run of equal elements that starts at i (i < n).
template <std::size_t S> std::size_t runEnd(const std::uint8_t* in, std::size_t i, std::size_t n) {
  std::size_t j = i + 1;
  if constexpr (S == 1) {
    const std::uint64_t pattern = std::uint64_t(in[i]) * 0x0101010101010101ULL;
    for (; j + 8 <= n; j += 8) {
      if (const std::uint64_t diff = load<8>(in + j) ^ pattern; diff != 0) {
        return j + std::size_t(std::countr_zero(diff)) / 8;
      }
    }
    while (j < n && in[j] == in[i]) {
      ++j;
    }
  } else {
    const std::uint64_t first = load<8>(in + i * 8);
    while (j < n && load<8>(in + j * 8) == first) {
      ++j;
    }
  }
  return j;
}

template <std::size_t S> void appendRuns(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out) {
  const std::size_t start = out.size();
  out.resize(start + bound<S>(n));
  auto* const begin = reinterpret_cast<std::uint8_t*>(out.data() + start);
  std::uint8_t* p = begin;
  const auto literal = [&](std::size_t from, std::size_t to) {
    if (to > from) {
      p = putHeader(p, to - from, false);
      std::memcpy(p, in + from * S, (to - from) * S);
      p += (to - from) * S;
    }
  };
  std::size_t i = 0;
  std::size_t literalStart = 0;
  while (i + minRun<S> <= n) {
    bool run = load<S>(in + i * S) == load<S>(in + (i + 1) * S);
    if constexpr (S == 1) {
      run = run && in[i] == in[i + 2];
    }
    if (!run) {
      ++i;
      continue;
    }
    const std::size_t end = runEnd<S>(in, i, n);
    literal(literalStart, i);
    p = putHeader(p, end - i, true);
    std::memcpy(p, in + i * S, S);
    p += S;
    i = end;
    literalStart = end;
  }
  literal(literalStart, n);
  out.resize(start + std::size_t(p - begin));
}

template <std::size_t S>
terrain::Result<void> readRuns(std::span<const std::byte>& in, std::uint8_t* out, std::size_t n,
                               std::string_view what) {
  const auto* const begin = reinterpret_cast<const std::uint8_t*>(in.data());
  const std::uint8_t* p = begin;
  const std::uint8_t* const end = begin + in.size();
  const auto where = [&] {
    return std::string(what) + ": at byte " + std::to_string(p - begin) + " of " + std::to_string(in.size()) + ", ";
  };
  std::size_t done = 0;
  while (done < n) {
    std::uint64_t v = 0;
    for (int shift = 0;; shift += 7) {
      if (p == end) {
        return fail(where() + "the runs end after " + std::to_string(done) + " of " + std::to_string(n) + " elements");
      }
      if (shift > 56) {
        return fail(where() + "a run header longer than 9 bytes");
      }
      const std::uint8_t b = *p++;
      v |= std::uint64_t(b & 0x7fU) << shift;
      if ((b & 0x80U) == 0) {
        break;
      }
    }
    const std::uint64_t count = (v >> 1) + 1;
    if (count > n - done) {
      return fail(where() + "a run of " + std::to_string(count) + " elements after " + std::to_string(done) +
                  " overflows the " + std::to_string(n) + " expected");
    }
    const auto c = std::size_t(count);
    if ((v & 1U) != 0) {
      if (std::size_t(end - p) < S) {
        return fail(where() + "a repeat of " + std::to_string(c) + " lacks its element");
      }
      if constexpr (S == 1) {
        std::memset(out + done, *p, c);
      } else {
        for (std::size_t k = 0; k < c; ++k) {
          std::memcpy(out + (done + k) * S, p, S);
        }
      }
      p += S;
    } else {
      if (std::size_t(end - p) / S < c) {
        return fail(where() + "a literal of " + std::to_string(c) + " elements with " +
                    std::to_string(std::size_t(end - p)) + " bytes left");
      }
      std::memcpy(out + done * S, p, c * S);
      p += c * S;
    }
    done += c;
  }
  in = in.subspan(std::size_t(p - begin));
  return {};
}

} // namespace

void appendByteRuns(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out) { appendRuns<1>(in, n, out); }

void appendWordRuns(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out) { appendRuns<8>(in, n, out); }

terrain::Result<void> readByteRuns(std::span<const std::byte>& in, std::span<std::uint8_t> out, std::string_view what) {
  return readRuns<1>(in, out.data(), out.size(), what);
}

terrain::Result<void> readWordRuns(std::span<const std::byte>& in, std::uint8_t* out, std::size_t words,
                                   std::string_view what) {
  return readRuns<8>(in, out, words, what);
}

void appendPlaneRuns(const std::uint8_t* planes, std::size_t n, std::vector<std::byte>& out) {
  for (std::size_t k = 0; k < 4; ++k) {
    appendByteRuns(planes + k * n, n, out);
  }
}

terrain::Result<void> readPlaneRuns(std::span<const std::byte>& in, std::uint8_t* planes, std::size_t n,
                                    std::string_view what) {
  for (std::size_t k = 0; k < 4; ++k) {
    if (auto runs = readByteRuns(in, {planes + k * n, n}, std::string(what) + " plane " + std::to_string(k)); !runs) {
      return runs;
    }
  }
  return {};
}

} // namespace parallel::codecs
