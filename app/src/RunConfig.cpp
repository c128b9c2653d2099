#include <app/RunConfig.h>

#include <parallel/Decomposition.h>
#include <parallel/PixelRegion.h>

#include <terrain/Process.h>
#include <terrain/TomlText.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <system_error>
#include <tuple>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace app {

namespace {

using terrain::fail;
using terrain::Result;

// The ranges, in one place; doc/configs.md lists them.
constexpr std::int64_t kMaxRanks = 4096;
constexpr std::int64_t kMaxFrames = 1'000'000;
constexpr std::int64_t kMaxTileParts = 64; // loadbalance::kMaxTileParts, which frameOf clamps to
constexpr std::int64_t kMaxViewport = 16384;
constexpr double kMaxThreshold = 1e6;                  // pixels
constexpr std::int64_t kMaxTriangles = 10'000'000'000; // per frame
constexpr std::uint64_t kMinBudget = 64ull << 10;
constexpr std::uint64_t kMaxBudget = 1ull << 40;
constexpr double kMaxBandwidth = 1e12; // bytes/s
constexpr double kMaxLatencyUs = 1e6;  // one second
constexpr std::size_t kMaxPathBytes = 4096;
constexpr std::size_t kMaxProblems = 20; // reported from one file; the rest are counted

constexpr std::array<std::string_view, 5> kModes = {"single", "sort-first", "sort-last", "hybrid", "auto"};
constexpr std::array<std::string_view, 5> kCompositors = {"serial", "direct-send", "binary-swap", "radix-k", "auto"};
// Codec.h's codecNames(), then auto (a test keeps the two lists equal).
constexpr std::array<std::string_view, 9> kCodecs = {"none",       "rle64", "rle-component", "rle-swizzle", "yuv420",
                                                     "yuv420-rle", "lz4",   "zstd",          "auto"};
constexpr std::array<std::string_view, 3> kBenchmarks = {"none", "no-render", "transmit-only"};
constexpr std::array<std::string_view, 3> kStorages = {"none", "hdd", "network"};
constexpr std::array<std::string_view, 2> kMeshes = {"adaptive", "full"};
// As loadbalance::balancerNames() (a test checks that they agree).
constexpr std::array<std::string_view, 4> kBalancers = {"static", "time-based", "lod-aware", "cache-aware"};
constexpr std::array<std::string_view, 2> kFills = {"footprint", "fragments"};
constexpr double kMaxSlowdown = 100;
constexpr double kMaxFillWeight = 1000; // triangles a pixel
// As terrain::gl::contextApiName (a test checks that they agree).
constexpr std::array<std::string_view, 3> kContexts = {"osmesa", "egl", "auto"};
constexpr std::int64_t kMaxGpu = 4095;

// ---- Values as given -------------------------------------------------------

// A TOML value that no key takes: a table, an array, a date or a time.
struct Other {
  std::string_view what; // "a table", "an array", ...
};
// One value as given: typed from TOML, or a flag's text read as its key's Kind.
using Input = std::variant<std::int64_t, double, bool, std::string, Other>;

// How a flag's text is read before the key's own checks. Text that does not
// read as the kind stays a string, so the key's message names it.
enum class Kind { Integer, Number, Boolean, Text };

// Shortest text that reads back to `v`; "inf", "nan".
std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return ec == std::errc{} ? std::string(buf.data(), end) : std::string("?");
}

// A range bound for a message: "1000000", not "1e+06".
std::string bound(double v) {
  return v == std::floor(v) && std::fabs(v) < 1e15 ? std::to_string(static_cast<std::int64_t>(v)) : shortest(v);
}

// `v` as a TOML float: "1.0", not "1", which would read as an integer.
std::string tomlFloat(double v) {
  std::string text = shortest(v);
  if (std::isfinite(v) && text.find_first_of(".e") == std::string::npos) {
    text += ".0";
  }
  return text;
}

// `s` onto `out` with quotes and backslashes escaped and each control
// character written with `controlFormat` (printf, one unsigned argument).
void appendEscaped(std::string& out, std::string_view s, const char* controlFormat) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20U || c == 0x7FU) {
      std::array<char, 8> hex{};
      std::snprintf(hex.data(), hex.size(), controlFormat, static_cast<unsigned>(c));
      out += hex.data();
    } else {
      out += ch;
    }
  }
}

// A string for a message: quoted, control characters escaped, long ones cut
// (at a character boundary).
std::string quotedText(std::string_view s) {
  constexpr std::size_t kShown = 64;
  std::size_t shown = std::min(s.size(), kShown);
  while (shown < s.size() && shown > 0 && (static_cast<unsigned char>(s[shown]) & 0xC0U) == 0x80U) {
    --shown;
  }
  std::string out = "\"";
  appendEscaped(out, s.substr(0, shown), "\\x%02x");
  out += shown < s.size() ? "...\"" : "\"";
  return out;
}

// A key for a message: bare when TOML would write it bare.
std::string keyText(std::string_view key) {
  const bool bare = !key.empty() && std::all_of(key.begin(), key.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.';
  });
  return bare ? std::string(key) : quotedText(key);
}

// What was given, for "expected ..., got <this>".
std::string describe(const Input& in) {
  if (const auto* v = std::get_if<std::int64_t>(&in)) {
    return std::to_string(*v);
  }
  if (const auto* v = std::get_if<double>(&in)) {
    return tomlFloat(*v);
  }
  if (const auto* v = std::get_if<bool>(&in)) {
    return *v ? "true" : "false";
  }
  if (const auto* v = std::get_if<std::string>(&in)) {
    return quotedText(*v);
  }
  return std::string(std::get<Other>(in).what);
}

template <std::size_t N> std::string joined(const std::array<std::string_view, N>& names) {
  std::string out;
  for (const auto name : names) {
    out += out.empty() ? "" : ", ";
    out += name;
  }
  return out;
}

Input inputOf(const toml::node& node) {
  if (const auto* v = node.as_integer()) {
    return v->get();
  }
  if (const auto* v = node.as_floating_point()) {
    return v->get();
  }
  if (const auto* v = node.as_boolean()) {
    return v->get();
  }
  if (const auto* v = node.as_string()) {
    return v->get();
  }
  if (node.is_table()) {
    return Other{"a table"};
  }
  if (node.is_array()) {
    return Other{"an array"};
  }
  if (node.is_date()) {
    return Other{"a date"};
  }
  if (node.is_time()) {
    return Other{"a time"};
  }
  return Other{"a date-time"};
}

Input inputOfText(Kind kind, std::string_view text) {
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (kind == Kind::Integer) {
    std::int64_t v = 0;
    const auto [used, ec] = std::from_chars(begin, end, v);
    if (ec == std::errc{} && used == end) {
      return v;
    }
  } else if (kind == Kind::Number) {
    double v = 0;
    const auto [used, ec] = std::from_chars(begin, end, v);
    if (ec == std::errc{} && used == end) {
      return v;
    }
  } else if (kind == Kind::Boolean && (text == "true" || text == "false")) {
    return text == "true";
  }
  return std::string(text);
}

// ---- Units -----------------------------------------------------------------

// Bytes as the shortest of "2T", "512M", "64K", "65537".
std::string formatBytes(std::uint64_t bytes) {
  constexpr std::array<std::pair<unsigned, char>, 4> kUnits = {{{40, 'T'}, {30, 'G'}, {20, 'M'}, {10, 'K'}}};
  for (const auto& [shift, unit] : kUnits) {
    const std::uint64_t scale = std::uint64_t{1} << shift;
    if (bytes >= scale && bytes % scale == 0) {
      return std::to_string(bytes / scale) + unit;
    }
  }
  return std::to_string(bytes);
}

// "115MB/s", "1Gbit/s", "1gbit", "100 Mbit/s", "1GiB/s": bytes per second.
// Byte units are case-sensitive (B: bytes) with decimal prefixes k K M G T
// and binary Ki Mi Gi Ti; bit units ("bit/s" or "bit", any case) take the
// decimal prefixes. nullopt when there is no number or no known unit.
std::optional<double> parseRate(std::string_view s) {
  const char* end = s.data() + s.size();
  double v = 0;
  auto [rest, ec] = std::from_chars(s.data(), end, v);
  if (ec != std::errc{}) {
    return std::nullopt;
  }
  while (rest != end && *rest == ' ') {
    ++rest;
  }
  const std::string_view unit(rest, static_cast<std::size_t>(end - rest));
  constexpr std::array<std::pair<std::string_view, double>, 10> kByteUnits = {{{"B/s", 1},
                                                                               {"kB/s", 1e3},
                                                                               {"KB/s", 1e3},
                                                                               {"MB/s", 1e6},
                                                                               {"GB/s", 1e9},
                                                                               {"TB/s", 1e12},
                                                                               {"KiB/s", 0x1p10},
                                                                               {"MiB/s", 0x1p20},
                                                                               {"GiB/s", 0x1p30},
                                                                               {"TiB/s", 0x1p40}}};
  for (const auto& [name, scale] : kByteUnits) {
    if (unit == name) {
      return v * scale;
    }
  }
  const std::string lower = terrain::lowerAscii(unit);
  constexpr std::array<std::pair<std::string_view, double>, 5> kBitPrefixes = {
      {{"", 1}, {"k", 1e3}, {"m", 1e6}, {"g", 1e9}, {"t", 1e12}}};
  for (const auto& [prefix, scale] : kBitPrefixes) {
    if (lower == std::string(prefix) + "bit" || lower == std::string(prefix) + "bit/s") {
      return v * scale / 8;
    }
  }
  return std::nullopt;
}

// A rate as "115MB/s" where that reads back exactly, else in B/s.
std::string formatRate(double bytesPerSecond) {
  constexpr std::array<std::pair<double, std::string_view>, 4> kUnits = {
      {{1e12, "TB/s"}, {1e9, "GB/s"}, {1e6, "MB/s"}, {1e3, "kB/s"}}};
  for (const auto& [scale, unit] : kUnits) {
    std::string text = shortest(bytesPerSecond / scale) + std::string(unit);
    if (bytesPerSecond >= scale && parseRate(text) == bytesPerSecond) {
      return text;
    }
  }
  return shortest(bytesPerSecond) + "B/s";
}

// "1280x1024" -> {1280, 1024}; nullopt unless two integers around an x.
std::optional<std::pair<std::int64_t, std::int64_t>> parseViewport(std::string_view s) {
  const char* end = s.data() + s.size();
  std::int64_t w = 0;
  std::int64_t h = 0;
  const auto [x, ec1] = std::from_chars(s.data(), end, w);
  if (ec1 != std::errc{} || x == end || (*x != 'x' && *x != 'X')) {
    return std::nullopt;
  }
  const auto [last, ec2] = std::from_chars(x + 1, end, h);
  if (ec2 != std::errc{} || last != end) {
    return std::nullopt;
  }
  return std::pair{w, h};
}

// ---- Checks shared by the file, the flags and checkRunConfig ---------------

Result<std::int64_t> integerIn(const Input& in, std::int64_t lo, std::int64_t hi) {
  const auto* v = std::get_if<std::int64_t>(&in);
  if (v != nullptr && *v >= lo && *v <= hi) {
    return *v;
  }
  return fail("expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + describe(in));
}

Result<double> numberIn(const Input& in, double lo, double hi, std::string_view unit) {
  std::optional<double> v;
  if (const auto* i = std::get_if<std::int64_t>(&in)) {
    v = static_cast<double>(*i);
  } else if (const auto* d = std::get_if<double>(&in)) {
    v = *d;
  }
  if (v && std::isfinite(*v) && *v >= lo && *v <= hi) {
    return *v;
  }
  return fail("expected a finite number" + std::string(unit) + " in " + bound(lo) + ".." + bound(hi) + ", got " +
              describe(in));
}

template <std::size_t N> Result<std::string> nameIn(const Input& in, const std::array<std::string_view, N>& names) {
  const auto* v = std::get_if<std::string>(&in);
  if (v != nullptr && std::find(names.begin(), names.end(), *v) != names.end()) {
    return *v;
  }
  return fail("expected one of " + joined(names) + ", got " + describe(in));
}

Result<std::uint64_t> budgetIn(const Input& in, std::uint64_t least = kMinBudget) {
  std::optional<std::uint64_t> v;
  if (const auto* i = std::get_if<std::int64_t>(&in); i != nullptr && *i >= 0) {
    v = static_cast<std::uint64_t>(*i);
  } else if (const auto* s = std::get_if<std::string>(&in)) {
    v = terrain::parseBytes(*s);
  }
  if (v && *v >= least && *v <= kMaxBudget) {
    return *v;
  }
  return fail("expected a byte size in " + formatBytes(least) + ".." + formatBytes(kMaxBudget) +
              " (K, M, G, T: powers of 1024), e.g. \"512M\", got " + describe(in));
}

// "RANK:FACTOR,..." as per-rank factors (ranks not named: 1); "" is none.
Result<std::vector<double>> parseSlowdown(std::string_view text) {
  std::vector<double> factors;
  std::vector<bool> named;
  if (text.empty()) {
    return factors;
  }
  const auto items = terrain::splitList(text);
  if (!items) {
    return fail("an empty item");
  }
  for (const std::string_view pair : *items) {
    const std::size_t colon = pair.find(':');
    if (colon == std::string_view::npos) {
      return fail("'" + std::string(pair) + "' has no ':'");
    }
    const std::string_view rankText = pair.substr(0, colon), factorText = pair.substr(colon + 1);
    int rank = -1;
    const auto r = std::from_chars(rankText.data(), rankText.data() + rankText.size(), rank);
    const double factor = terrain::parseNumber(factorText).value_or(0);
    if (r.ec != std::errc{} || r.ptr != rankText.data() + rankText.size() || rank < 0 || rank >= kMaxRanks) {
      return fail("rank '" + std::string(rankText) + "'");
    }
    if (!std::isfinite(factor) || factor < 1 || factor > kMaxSlowdown) {
      return fail("factor '" + std::string(factorText) + "' of rank " + std::to_string(rank));
    }
    if (std::size_t(rank) >= factors.size()) {
      factors.resize(std::size_t(rank) + 1, 1.0);
      named.resize(std::size_t(rank) + 1, false);
    }
    if (named[std::size_t(rank)]) {
      return fail("rank " + std::to_string(rank) + " named twice");
    }
    named[std::size_t(rank)] = true;
    factors[std::size_t(rank)] = factor;
  }
  return factors;
}

std::string formatSlowdown(const std::vector<double>& factors) {
  std::string out;
  for (std::size_t k = 0; k < factors.size(); ++k) {
    if (factors[k] != 1.0) {
      out += (out.empty() ? "" : ",") + std::to_string(k) + ":" + shortest(factors[k]);
    }
  }
  return out;
}

// ---- The keys --------------------------------------------------------------

using Getter = Input (*)(const RunConfig&);
using Setter = Result<void> (*)(RunConfig&, const Input&);

struct Field {
  RunConfigKey info;
  Kind kind;  // how a flag's text is read
  Getter get; // the field as the file would give it
  Setter set; // checks, then sets; leaves the config unchanged on error
};

template <auto Member> using MemberType = std::remove_cvref_t<decltype(std::declval<RunConfig&>().*Member)>;

template <auto Member, std::int64_t Lo, std::int64_t Hi> constexpr Field integerField(RunConfigKey info) {
  return {info, Kind::Integer, [](const RunConfig& c) -> Input { return static_cast<std::int64_t>(c.*Member); },
          [](RunConfig& c, const Input& in) -> Result<void> {
            auto v = integerIn(in, Lo, Hi);
            if (!v) {
              return fail(v.error());
            }
            c.*Member = static_cast<MemberType<Member>>(*v);
            return {};
          }};
}

template <auto Member, const auto& Names> constexpr Field nameField(RunConfigKey info) {
  return {info, Kind::Text, [](const RunConfig& c) -> Input { return c.*Member; },
          [](RunConfig& c, const Input& in) -> Result<void> {
            auto v = nameIn(in, Names);
            if (!v) {
              return fail(v.error());
            }
            c.*Member = std::move(*v);
            return {};
          }};
}

template <auto Member> constexpr Field boolField(RunConfigKey info) {
  return {info, Kind::Boolean, [](const RunConfig& c) -> Input { return c.*Member; },
          [](RunConfig& c, const Input& in) -> Result<void> {
            const auto* v = std::get_if<bool>(&in);
            if (v == nullptr) {
              return fail("expected true or false, got " + describe(in));
            }
            c.*Member = *v;
            return {};
          }};
}

template <auto Member, std::uint64_t Least = kMinBudget> constexpr Field budgetField(RunConfigKey info) {
  return {info, Kind::Text, [](const RunConfig& c) -> Input { return formatBytes(c.*Member); },
          [](RunConfig& c, const Input& in) -> Result<void> {
            auto v = budgetIn(in, Least);
            if (!v) {
              return fail(v.error());
            }
            c.*Member = *v;
            return {};
          }};
}

// In file order: top-level keys, then [render], then [link].
constexpr std::array<Field, 34> kFields = {
    integerField<&RunConfig::ranks, 0, kMaxRanks>(
        {"ranks", "ranks", "N", "Ranks the configuration is written for (0: any); must match the launch"}),
    Field{{"mode", "mode", "NAME",
           "single, sort-first (vertical screen strips), sort-last (data ranges), hybrid (strips over groups, "
           "ranges within a group) or auto (rank 0 picks mode, groups and compositor by the scaling model)"},
          Kind::Text,
          [](const RunConfig& c) -> Input { return std::string(modeName(c.mode)); },
          [](RunConfig& c, const Input& in) -> Result<void> {
            auto name = nameIn(in, kModes);
            if (!name) {
              return fail(name.error());
            }
            c.mode = parseMode(*name).value();
            return {};
          }},
    integerField<&RunConfig::groups, 0, kMaxRanks>(
        {"groups", "groups", "G",
         "Hybrid: groups of ranks, one screen strip each, the ranks of a group splitting its data; must divide "
         "the rank count (0: the divisor nearest its square root)"}),
    nameField<&RunConfig::compositor, kCompositors>(
        {"compositor", "compositor", "NAME",
         "Sort-last compositing: serial, direct-send, binary-swap, radix-k or auto"}),
    nameField<&RunConfig::benchmark, kBenchmarks>(
        {"benchmark", "benchmark", "NAME",
         "none, no-render (read back, send, composite without drawing) or transmit-only (send frame-sized data)"}),
    boolField<&RunConfig::roi>(
        {"roi", "roi", "true|false", "Region of interest: read back, send and composite only the drawn blocks", true}),
    nameField<&RunConfig::codec, kCodecs>(
        {"codec", "codec", "NAME",
         "Image codec: none, rle64, rle-component, rle-swizzle, yuv420, yuv420-rle, lz4, zstd or auto"}),
    boolField<&RunConfig::lossy>(
        {"lossy", "lossy", "true|false", "codec = auto may pick the lossy codecs (yuv420, yuv420-rle)", true}),
    nameField<&RunConfig::balancer, kBalancers>(
        {"balancer", "balancer", "NAME", "Load balancing: static, time-based, lod-aware or cache-aware"}),
    Field{{"fill_weight", "fill-weight", "auto|TRIANGLES",
           "lod-aware, cache-aware: triangles one pixel of a tile's footprint costs to fill, or auto "
           "(fitted on the run)"},
          Kind::Number,
          [](const RunConfig& c) -> Input { return c.fillWeight < 0 ? Input(std::string("auto")) : c.fillWeight; },
          [](RunConfig& c, const Input& in) -> Result<void> {
            // -1 is "auto".
            if (const auto* s = std::get_if<std::string>(&in); s != nullptr && *s == "auto") {
              c.fillWeight = -1;
              return {};
            }
            auto v = numberIn(in, 0, kMaxFillWeight, " of triangles per pixel");
            if (!v) {
              return fail("expected \"auto\" or a finite number of triangles per pixel in 0.." + bound(kMaxFillWeight) +
                          ", got " + describe(in));
            }
            c.fillWeight = *v;
            return {};
          }},
    nameField<&RunConfig::fill, kFills>(
        {"fill", "fill", "NAME",
         "lod-aware, cache-aware: a tile's fill is the pixels its bounding box covers on screen (footprint), or "
         "those times the share of them it filled when last drawn (fragments: an occlusion query per tile)"}),
    boolField<&RunConfig::measuredCosts>(
        {"measured_costs", "measured-costs", "true|false",
         "lod-aware, cache-aware: correct each tile's modelled cost by the ranks' measured draw times (false: the "
         "model alone)"}),
    integerField<&RunConfig::tileParts, 1, kMaxTileParts>(
        {"tile_parts", "tile-parts", "N",
         "Sort-last: units each tile of the set takes on the ranges' axis, so a range may end inside a tile and "
         "its rank draw that part of the tile's triangles (1: whole tiles, as the thesis's ranges)"}),
    Field{{"slowdown", "slowdown", "RANK:FACTOR,...",
           "Emulated slower ranks: rank RANK uploads, draws and reads back FACTOR times as long, e.g. \"1:2\""},
          Kind::Text,
          [](const RunConfig& c) -> Input { return formatSlowdown(c.slowdown); },
          [](RunConfig& c, const Input& in) -> Result<void> {
            const auto* s = std::get_if<std::string>(&in);
            auto v = s != nullptr ? parseSlowdown(*s) : Result<std::vector<double>>(fail("not text"));
            if (!v) {
              return fail("expected RANK:FACTOR pairs separated by commas, each rank in 0.." +
                          std::to_string(kMaxRanks - 1) + " once and each factor a number in 1.." +
                          shortest(kMaxSlowdown) + ", e.g. \"1:2\" (\"\": none), got " + describe(in) +
                          (s != nullptr ? ": " + v.error() : ""));
            }
            c.slowdown = std::move(*v);
            return {};
          }},
    nameField<&RunConfig::gl, kContexts>(
        {"gl", "gl", "NAME", "OpenGL context: osmesa (CPU), egl (headless, a GPU if there is one) or auto"}),
    Field{{"gpu", "gpu", "local-rank|N", "EGL device per rank: local-rank (the rank's index on its node) or an index"},
          Kind::Text,
          [](const RunConfig& c) -> Input {
            return c.gpu < 0 ? Input(std::string("local-rank")) : Input(static_cast<std::int64_t>(c.gpu));
          },
          [](RunConfig& c, const Input& in) -> Result<void> {
            // -1 is "local-rank"; an index is an integer, or a flag's digits.
            std::optional<std::int64_t> index;
            if (const auto* s = std::get_if<std::string>(&in); s != nullptr && *s == "local-rank") {
              index = -1;
            } else if (s != nullptr) {
              std::int64_t n = -1;
              const auto r = std::from_chars(s->data(), s->data() + s->size(), n);
              if (r.ec == std::errc{} && r.ptr == s->data() + s->size() && n >= 0) {
                index = n;
              }
            } else if (const auto* n = std::get_if<std::int64_t>(&in); n != nullptr && *n >= 0) {
              index = *n;
            }
            if (!index || *index > kMaxGpu) {
              return fail("expected \"local-rank\" or a GPU index in 0.." + std::to_string(kMaxGpu) + ", got " +
                          describe(in));
            }
            c.gpu = static_cast<int>(*index);
            return {};
          }},
    Field{{"render.path", "path", "NAME|FILE", "Camera path: turn, zoom, flyover, or a keyframe file"},
          Kind::Text,
          [](const RunConfig& c) -> Input { return c.path; },
          [](RunConfig& c, const Input& in) -> Result<void> {
            const auto* v = std::get_if<std::string>(&in);
            if (v == nullptr || v->empty() || v->size() > kMaxPathBytes || v->find('\0') != std::string::npos) {
              return fail("expected a camera path name (turn, zoom, flyover) or a keyframe file, got " + describe(in));
            }
            c.path = *v;
            return {};
          }},
    integerField<&RunConfig::frames, 1, kMaxFrames>({"render.frames", "frames", "N", "Frames along the path"}),
    Field{{"render.size", "size", "WxH", "Viewport, pixels, e.g. 1280x1024"},
          Kind::Text,
          [](const RunConfig& c) -> Input { return std::to_string(c.width) + "x" + std::to_string(c.height); },
          [](RunConfig& c, const Input& in) -> Result<void> {
            const auto* s = std::get_if<std::string>(&in);
            const auto v = s != nullptr ? parseViewport(*s) : std::nullopt;
            const auto inRange = [](std::int64_t n) { return n >= 1 && n <= kMaxViewport; };
            if (!v || !inRange(v->first) || !inRange(v->second)) {
              return fail("expected WIDTHxHEIGHT, each in 1.." + std::to_string(kMaxViewport) +
                          ", e.g. \"1280x1024\", got " + describe(in));
            }
            // One limit for every mode, checked here: the frames a run composites and sends hold at most this.
            if (v->first * v->second > parallel::maxImagePixels) {
              return fail(*s + " is " + std::to_string(v->first * v->second) + " pixels, more than the " +
                          std::to_string(parallel::maxImagePixels) + " (64 Mi, e.g. 8192x8192 or 16384x4096) a frame " +
                          "may hold");
            }
            c.width = static_cast<int>(v->first);
            c.height = static_cast<int>(v->second);
            return {};
          }},
    Field{{"render.threshold", "threshold", "PIXELS", "Screen-space error threshold, pixels (0: full resolution)"},
          Kind::Number,
          [](const RunConfig& c) -> Input { return c.threshold; },
          [](RunConfig& c, const Input& in) -> Result<void> {
            auto v = numberIn(in, 0, kMaxThreshold, " of pixels");
            if (!v) {
              return fail(v.error());
            }
            c.threshold = *v;
            return {};
          }},
    integerField<&RunConfig::triangleBudget, 0, kMaxTriangles>(
        {"render.triangle_budget", "triangle-budget", "N", "Most triangles per frame (0: no limit)"}),
    budgetField<&RunConfig::ramBudget>(
        {"render.ram_budget", "ram-budget", "SIZE", "RAM pool of decoded tiles, e.g. 512M"}),
    budgetField<&RunConfig::gpuBudget>({"render.gpu_budget", "gpu-budget", "SIZE", "GPU mesh cache, e.g. 1G"}),
    budgetField<&RunConfig::uploadBudget>(
        {"render.upload_budget", "upload-budget", "SIZE", "Most mesh bytes uploaded per frame (at least one tile)"}),
    budgetField<&RunConfig::primeBudget, 0>(
        {"render.prime_budget", "prime-budget", "SIZE",
         "Coarsest whole levels loaded before the first frame and kept on the GPU, e.g. 8M (0: none)"}),
    nameField<&RunConfig::meshes, kMeshes>(
        {"render.meshes", "meshes", "NAME",
         "Tile meshes: adaptive (each tile simplified within the threshold's slack) or full (every grid cell)"}),
    nameField<&RunConfig::storage, kStorages>(
        {"render.storage", "storage", "NAME", "Storage model: none, hdd (140 MB/s, 8 ms) or network (110 MB/s, 2 ms)"}),
    boolField<&RunConfig::complete>(
        {"render.complete", "complete", "true|false", "Wait for every wanted tile before each frame", true}),
    boolField<&RunConfig::waitForTiles>(
        {"render.wait_for_tiles", "wait-for-tiles", "true|false",
         "Each rank's frame waits for its share's tiles, and the wait counts in its time (out-of-core runs)", true}),
    boolField<&RunConfig::rankColours>(
        {"render.rank_colours", "rank-colours", "true|false", "Tint tiles by the rank that draws them", true}),
    boolField<&RunConfig::recordSet>(
        {"render.record_set", "record-set", "true|false",
         "Rank 0's statistics line holds the frame's rendering set (each tile's columns, triangles, bytes, "
         "footprint): the trace scenarios/predict-scaling.sh predicts from",
         true}),
    integerField<&RunConfig::every, 0, kMaxFrames>(
        {"render.every", "every", "N", "Write every Nth frame as PNG (0: none)"}),
    Field{{"link.bandwidth", "link-bandwidth", "RATE", "Virtual-cluster link bandwidth, e.g. 115MB/s or 1Gbit/s"},
          Kind::Text,
          [](const RunConfig& c) -> Input { return formatRate(c.linkBandwidth); },
          [](RunConfig& c, const Input& in) -> Result<void> {
            const auto* s = std::get_if<std::string>(&in);
            const auto v = s != nullptr ? parseRate(*s) : std::nullopt;
            if (!v || !std::isfinite(*v) || *v <= 0 || *v > kMaxBandwidth) {
              return fail("expected a rate with a unit, above 0 and at most 1TB/s, e.g. \"115MB/s\" or \"1Gbit/s\" "
                          "(units: doc/configs.md), got " +
                          describe(in));
            }
            c.linkBandwidth = *v;
            return {};
          }},
    Field{{"link.latency_us", "link-latency-us", "MICROSECONDS", "Virtual-cluster latency per message, microseconds"},
          Kind::Number,
          [](const RunConfig& c) -> Input {
            // 15 digits, so that 50e-6 s reads back as 50 us, not 50.00000000000001.
            std::array<char, 32> buf{};
            const auto [end, ec] =
                std::to_chars(buf.data(), buf.data() + buf.size(), c.linkLatency * 1e6, std::chars_format::general, 15);
            double us = c.linkLatency * 1e6;
            if (ec == std::errc{}) {
              std::from_chars(buf.data(), end, us);
            }
            return us;
          },
          [](RunConfig& c, const Input& in) -> Result<void> {
            auto v = numberIn(in, 0, kMaxLatencyUs, " of microseconds");
            if (!v) {
              return fail(v.error());
            }
            c.linkLatency = *v / 1e6;
            return {};
          }},
};

constexpr auto kKeys = [] {
  std::array<RunConfigKey, kFields.size()> keys{};
  for (std::size_t i = 0; i < kFields.size(); ++i) {
    keys[i] = kFields[i].info;
  }
  return keys;
}();

const Field* findField(std::string_view key) {
  const auto* f =
      std::find_if(kFields.begin(), kFields.end(), [&](const Field& field) { return field.info.key == key; });
  return f != kFields.end() ? f : nullptr;
}

// "render" of "render.frames"; "" for a top-level key.
std::string_view sectionOf(std::string_view key) {
  const auto dot = key.find('.');
  return dot == std::string_view::npos ? std::string_view{} : key.substr(0, dot);
}

// The keys of `section` ("" for the top level) without the section: "path, frames, ...".
std::string validKeys(std::string_view section) {
  std::string keys;
  for (const Field& f : kFields) {
    if (sectionOf(f.info.key) == section) {
      keys += keys.empty() ? "" : ", ";
      keys += section.empty() ? f.info.key : f.info.key.substr(section.size() + 1);
    }
  }
  return keys;
}

// "[render], [link]".
std::string validTables() {
  std::string tables;
  for (const Field& f : kFields) {
    const std::string table = "[" + std::string(sectionOf(f.info.key)) + "]";
    if (table != "[]" && tables.find(table) == std::string::npos) {
      tables += tables.empty() ? table : ", " + table;
    }
  }
  return tables;
}

// ---- Reading a file --------------------------------------------------------

struct Problem {
  std::uint32_t line = 0; // 0: not in the text
  std::uint32_t column = 0;
  std::string text;
};

// The problems of one text, reported together in text order.
class Problems {
public:
  explicit Problems(const std::string& source) : source_(source) {}
  void add(const toml::source_region& at, std::string text) {
    list_.push_back({at.begin.line, at.begin.column, std::move(text)});
  }
  bool empty() const { return list_.empty(); }
  std::string message() {
    std::stable_sort(list_.begin(), list_.end(), [](const Problem& a, const Problem& b) {
      return std::tie(a.line, a.column) < std::tie(b.line, b.column);
    });
    std::string out;
    for (std::size_t i = 0; i < list_.size() && i < kMaxProblems; ++i) {
      out += out.empty() ? "" : "\n";
      out += at(list_[i].line, list_[i].column) + list_[i].text;
    }
    if (list_.size() > kMaxProblems) {
      out += "\n" + source_ + ": and " + std::to_string(list_.size() - kMaxProblems) + " more problems";
    }
    return out;
  }
  // "file:3:8: ", or "file: " outside the text.
  std::string at(std::uint32_t line, std::uint32_t column) const {
    return line == 0 ? source_ + ": " : source_ + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
  }

private:
  const std::string& source_;
  std::vector<Problem> list_;
};

void readTable(const toml::table& table, std::string_view section, RunConfig& config, Problems& problems) {
  for (auto&& entry : table) {
    const toml::key& k = entry.first;
    const toml::node& node = entry.second;
    const std::string name = section.empty() ? std::string(k.str()) : std::string(section) + "." + std::string(k.str());
    const bool isSection = section.empty() && std::any_of(kFields.begin(), kFields.end(), [&](const Field& f) {
                             return sectionOf(f.info.key) == k.str();
                           });
    if (isSection) {
      if (const auto* sub = node.as_table()) {
        readTable(*sub, k.str(), config, problems);
      } else {
        problems.add(node.source(), name + ": expected a table [" + name + "], got " + describe(inputOf(node)));
      }
      continue;
    }
    const Field* field = findField(name);
    if (field == nullptr) {
      std::string what = node.is_table() ? "unknown table [" + keyText(name) + "]" : "unknown key " + keyText(name);
      if (!section.empty()) {
        what += " (valid keys in [" + std::string(section) + "]: " + validKeys(section) + ")";
      } else if (node.is_table()) {
        what += " (valid tables: " + validTables() + ")";
      } else {
        what += " (valid top-level keys: " + validKeys("") + "; tables: " + validTables() + ")";
      }
      problems.add(k.source(), std::move(what));
      continue;
    }
    if (auto set = field->set(config, inputOf(node)); !set) {
      problems.add(node.source(), name + ": " + set.error());
    }
  }
}

// "over the 1 MiB limit of a run configuration".
std::string overTheLimit() {
  return "over the " + std::to_string(kMaxRunConfigBytes >> 20) + " MiB limit of a run configuration";
}

std::string tooLarge(const std::string& source, std::uintmax_t bytes) {
  return source + ": " + std::to_string(bytes) + " bytes, " + overTheLimit();
}

std::string lastError() { return std::generic_category().message(errno); }

struct CloseFile {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

Result<std::string> readConfigFile(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (status.type() == fs::file_type::not_found) {
    return fail(path + ": no such file");
  }
  if (ec) {
    return fail(path + ": cannot read: " + ec.message());
  }
  if (fs::is_directory(status)) {
    return fail(path + ": is a directory, expected a TOML file");
  }
  if (!fs::is_regular_file(status)) {
    return fail(path + ": not a regular file");
  }
  if (const std::uintmax_t size = fs::file_size(path, ec); !ec && size > kMaxRunConfigBytes) {
    return fail(tooLarge(path, size));
  }
  const std::unique_ptr<std::FILE, CloseFile> file(std::fopen(path.c_str(), "rb"));
  if (!file) {
    return fail(path + ": cannot read: " + lastError());
  }
  // One byte over the limit tells a file that grew since the size check.
  std::string text(kMaxRunConfigBytes + 1, '\0');
  const std::size_t n = std::fread(text.data(), 1, text.size(), file.get());
  if (std::ferror(file.get()) != 0) {
    return fail(path + ": cannot read: " + lastError());
  }
  if (n > kMaxRunConfigBytes) {
    return fail(path + ": " + overTheLimit());
  }
  text.resize(n);
  return text;
}

} // namespace

std::span<const RunConfigKey> runConfigKeys() { return kKeys; }

Result<RunConfig> parseRunConfig(std::string_view tomlText, const std::string& sourceName, RunConfig base) {
  try {
    if (tomlText.size() > kMaxRunConfigBytes) {
      return fail(tooLarge(sourceName, tomlText.size()));
    }
    if (auto ascii = terrain::checkTomlText(tomlText, sourceName); !ascii) {
      return fail(ascii.error());
    }
    Problems problems(sourceName);
    toml::table doc;
#if TOML_EXCEPTIONS
    try {
      doc = toml::parse(tomlText, std::string_view(sourceName));
    } catch (const toml::parse_error& e) {
      return fail(problems.at(e.source().begin.line, e.source().begin.column) +
                  "malformed TOML: " + std::string(e.description()));
    }
#else
    toml::parse_result parsed = toml::parse(tomlText, std::string_view(sourceName));
    if (!parsed) {
      const toml::parse_error& e = parsed.error();
      return fail(problems.at(e.source().begin.line, e.source().begin.column) +
                  "malformed TOML: " + std::string(e.description()));
    }
    doc = std::move(parsed).table();
#endif
    readTable(doc, "", base, problems);
    if (!problems.empty()) {
      return fail(problems.message());
    }
    return base;
  } catch (const std::exception& e) {
    return fail(sourceName + ": " + e.what());
  }
}

Result<RunConfig> loadRunConfig(const std::string& path, RunConfig base) {
  try {
    auto text = readConfigFile(path);
    if (!text) {
      return fail(text.error());
    }
    return parseRunConfig(*text, path, std::move(base));
  } catch (const std::exception& e) {
    return fail(path + ": " + e.what());
  }
}

Result<void> setRunConfigField(RunConfig& config, std::string_view key, std::string_view text) {
  try {
    const Field* field = findField(key);
    if (field == nullptr) {
      std::string keys;
      for (const Field& f : kFields) {
        keys += keys.empty() ? "" : ", ";
        keys += f.info.key;
      }
      return fail("unknown key " + keyText(key) + " (valid keys: " + keys + ")");
    }
    if (auto set = field->set(config, inputOfText(field->kind, text)); !set) {
      return fail(std::string(key) + ": " + set.error());
    }
    return {};
  } catch (const std::exception& e) {
    return fail(std::string(key) + ": " + e.what());
  }
}

int effectiveGroups(const RunConfig& config, int launchedRanks) {
  if (config.mode != Mode::Hybrid) {
    return 1;
  }
  if (config.groups != 0) {
    return config.groups;
  }
  // The divisor of the rank count nearest its square root (ties to fewer groups): as many groups as ranks in each.
  int best = 1;
  for (int g = 1; g <= launchedRanks; ++g) {
    if (launchedRanks % g == 0 &&
        std::abs(g - std::sqrt(double(launchedRanks))) < std::abs(best - std::sqrt(double(launchedRanks))) - 1e-9) {
      best = g;
    }
  }
  return best;
}

Result<void> checkRunConfig(const RunConfig& config, int launchedRanks) {
  try {
    std::vector<std::string> problems;
    // Each field through its own setter: the same ranges as the file and the flags.
    RunConfig scratch = config;
    for (const Field& f : kFields) {
      if (auto set = f.set(scratch, f.get(config)); !set) {
        problems.push_back(std::string(f.info.key) + ": " + set.error());
      }
    }
    const std::string mode = "mode = \"" + std::string(modeName(config.mode)) + "\"";
    const std::string launched =
        "launched on " + std::to_string(launchedRanks) + (launchedRanks == 1 ? " rank" : " ranks");
    if (launchedRanks < 1) {
      problems.push_back(launched + ", expected at least 1");
    } else {
      if (config.ranks != 0 && config.ranks != launchedRanks) {
        problems.push_back("ranks = " + std::to_string(config.ranks) + ": the configuration is written for " +
                           std::to_string(config.ranks) + " ranks, " + launched);
      }
      if (config.mode == Mode::Single && launchedRanks != 1) {
        problems.push_back(mode + " runs on 1 rank, " + launched + " (use sort-first or sort-last)");
      }
      if (config.mode == Mode::Hybrid) {
        if (auto layout = parallel::hybridLayout(launchedRanks, effectiveGroups(config, launchedRanks)); !layout) {
          problems.push_back("groups = " + std::to_string(config.groups) + ": " + layout.error() + ", " + launched);
        }
      }
    }
    if (config.groups != 0 && config.mode == Mode::Auto) {
      problems.push_back("groups = " + std::to_string(config.groups) +
                         ": mode = \"auto\" picks the groups itself (leave groups 0, or set mode = \"hybrid\")");
    } else if (config.groups != 0 && config.mode != Mode::Hybrid) {
      problems.push_back("groups = " + std::to_string(config.groups) + " groups the ranks of mode = \"hybrid\"; " +
                         mode + " has none");
    }
    if (config.compositor != "auto" && !parallel::composites(config.mode)) {
      problems.push_back("compositor = " + quotedText(config.compositor) +
                         " applies to sort-last and hybrid only, not " + mode + " (leave it \"auto\")");
    }
    if (config.tileParts != RunConfig{}.tileParts && !parallel::composites(config.mode)) {
      problems.push_back("tile_parts = " + std::to_string(config.tileParts) +
                         " cuts the tiles of sort-last's and hybrid's ranges; " + mode + " has none");
    }
    if (config.roi && config.mode == Mode::Single) {
      problems.push_back("roi = true applies to sort-first and sort-last, which send pixels; " + mode + " does not");
    }
    if (config.codec != "none" && config.mode == Mode::Single) {
      problems.push_back("codec = " + quotedText(config.codec) +
                         " applies to sort-first and sort-last, which send pixels; " + mode + " does not");
    }
    if (config.lossy && config.codec != "auto") {
      problems.push_back("lossy = true lets codec = \"auto\" pick a lossy codec; codec = " + quotedText(config.codec) +
                         " is fixed (name yuv420 or yuv420-rle to use one)");
    }
    const bool parallel = config.mode != Mode::Single;
    if (config.balancer != "static" && !parallel) {
      problems.push_back("balancer = " + quotedText(config.balancer) + " splits the frame between ranks; " + mode +
                         " does not");
    }
    const bool costsTiles = config.balancer == "lod-aware" || config.balancer == "cache-aware";
    if (config.fillWeight != kDefaultFillWeight && !costsTiles) {
      problems.push_back("fill_weight weighs fill in the lod-aware and cache-aware balancers' costs; balancer = " +
                         quotedText(config.balancer) + " does not cost tiles");
    }
    if (config.fill != RunConfig{}.fill && !costsTiles) {
      problems.push_back("fill = " + quotedText(config.fill) +
                         " measures fill for the lod-aware and cache-aware balancers' costs; balancer = " +
                         quotedText(config.balancer) + " does not cost tiles");
    }
    if (config.measuredCosts != RunConfig{}.measuredCosts && !costsTiles) {
      problems.push_back("measured_costs = false leaves the lod-aware and cache-aware balancers' costs to the model; "
                         "balancer = " +
                         quotedText(config.balancer) + " does not cost tiles");
    }
    if (config.recordSet && !parallel) {
      problems.push_back("render.record_set = true records the set rank 0 splits; " + mode +
                         " splits nothing (run mpirun -n 1 parterra-render --mode sort-last)");
    }
    if (config.rankColours && !parallel) {
      problems.push_back("rank_colours = true tints each rank's share; " + mode + " has one rank");
    }
    if (config.waitForTiles && config.complete) {
      problems.push_back("render.wait_for_tiles = true times the wait that render.complete = true leaves out: "
                         "set one of them");
    }
    for (std::size_t k = 0; k < config.slowdown.size(); ++k) {
      if (config.slowdown[k] != 1.0 && (!parallel || int(k) >= launchedRanks)) {
        problems.push_back("slowdown names rank " + std::to_string(k) + ", but " +
                           (parallel ? launched : mode + " has no ranks to slow"));
        break;
      }
    }
    if (config.gpu >= 0 && config.gl == "osmesa") {
      problems.push_back("gpu = " + std::to_string(config.gpu) +
                         " picks an EGL device; gl = \"osmesa\" draws on the CPU (set gl = \"egl\" or \"auto\")");
    }
    if (config.benchmark != "none" && config.mode == Mode::Single) {
      problems.push_back("benchmark = " + quotedText(config.benchmark) +
                         " measures sending and compositing, which a single rank does not do (" + mode + ")");
    }
    if (problems.empty()) {
      return {};
    }
    std::string message;
    for (const auto& p : problems) {
      message += message.empty() ? p : "\n" + p;
    }
    return fail(message);
  } catch (const std::exception& e) {
    return fail(std::string("run configuration: ") + e.what());
  }
}

namespace {

// A field's value as the file writes it (`quoted`: strings as TOML basic
// strings) or as a flag gives it.
std::string valueText(const Input& v, bool quoted) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) {
    return std::to_string(*i);
  }
  if (const auto* d = std::get_if<double>(&v)) {
    return tomlFloat(*d);
  }
  if (const auto* b = std::get_if<bool>(&v)) {
    return *b ? "true" : "false";
  }
  std::string out;
  if (const auto* str = std::get_if<std::string>(&v)) {
    if (!quoted) {
      return *str;
    }
    out += '"';
    appendEscaped(out, *str, "\\u%04x"); // TOML's basic-string escape
    out += '"';
  }
  return out;
}

} // namespace

std::string runConfigValue(const RunConfig& config, std::string_view key) {
  for (const Field& f : kFields) {
    if (f.info.key == key) {
      return valueText(f.get(config), false);
    }
  }
  return "";
}

std::string formatRunConfig(const RunConfig& config) {
  std::string out = "# parterra run configuration (doc/configs.md)\n";
  std::string_view section;
  for (const Field& f : kFields) {
    const std::string_view s = sectionOf(f.info.key);
    if (s != section) {
      out += "\n[" + std::string(s) + "]\n";
      section = s;
    }
    out += std::string(s.empty() ? f.info.key : f.info.key.substr(s.size() + 1)) + " = " +
           valueText(f.get(config), true) + "\n";
  }
  return out;
}

} // namespace app
