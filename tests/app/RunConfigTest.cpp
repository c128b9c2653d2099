#include <app/RunConfig.h>
#include <parallel/Codec.h>

#include <loadbalance/Balancer.h>
#include <loadbalance/RenderingSet.h>
#include <terrain/gl/OffscreenContext.h>

#include "TestSupport.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <sys/stat.h>
#include <vector>

using namespace app;
using namespace parallel;
using parterra::test::ScratchDir;

namespace {

namespace fs = std::filesystem;

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// Every expected part appears in the error; the message is printed when one does not.
void expectErrorNames(const std::string& error, const std::vector<std::string>& parts) {
  for (const auto& part : parts) {
    EXPECT_TRUE(contains(error, part)) << "missing \"" << part << "\" in:\n" << error;
  }
}

std::string parseError(const std::string& toml, const std::string& source = "run.toml") {
  auto parsed = parseRunConfig(toml, source);
  EXPECT_FALSE(parsed.ok()) << toml;
  return parsed.ok() ? std::string() : parsed.error();
}

// Every field away from its default, as a file and as flags.
constexpr const char* kEveryKey = R"(ranks = 4
mode = "hybrid"
groups = 2
compositor = "binary-swap"
benchmark = "no-render"
roi = true
codec = "auto"
lossy = true
balancer = "cache-aware"
fill_weight = 0.25
fill = "fragments"
measured_costs = false
tile_parts = 4
slowdown = "1:2,3:1.5"
gl = "egl"
gpu = 3

[render]
path = "scenarios/paths/coast-pass.toml"
frames = 120
size = "1920x1080"
threshold = 2.5
triangle_budget = 3000000
ram_budget = "2G"
gpu_budget = "768M"
upload_budget = "8M"
prime_budget = "0"
meshes = "full"
storage = "hdd"
complete = true
wait_for_tiles = true
rank_colours = true
record_set = true
every = 0

[link]
bandwidth = "1Gbit/s"
latency_us = 120
)";

const std::map<std::string, std::string> kEveryFlag = {
    {"ranks", "4"},
    {"mode", "hybrid"},
    {"groups", "2"},
    {"compositor", "binary-swap"},
    {"benchmark", "no-render"},
    {"roi", "true"},
    {"codec", "auto"},
    {"lossy", "true"},
    {"balancer", "cache-aware"},
    {"fill_weight", "0.25"},
    {"fill", "fragments"},
    {"measured_costs", "false"},
    {"tile_parts", "4"},
    {"slowdown", "1:2,3:1.5"},
    {"gl", "egl"},
    {"gpu", "3"},
    {"render.path", "scenarios/paths/coast-pass.toml"},
    {"render.frames", "120"},
    {"render.size", "1920x1080"},
    {"render.threshold", "2.5"},
    {"render.triangle_budget", "3000000"},
    {"render.ram_budget", "2G"},
    {"render.gpu_budget", "768M"},
    {"render.upload_budget", "8M"},
    {"render.prime_budget", "0"},
    {"render.meshes", "full"},
    {"render.storage", "hdd"},
    {"render.complete", "true"},
    {"render.wait_for_tiles", "true"},
    {"render.rank_colours", "true"},
    {"render.record_set", "true"},
    {"render.every", "0"},
    {"link.bandwidth", "1Gbit/s"},
    {"link.latency_us", "120"},
};

std::string sourceFile(const std::string& relative) {
  std::ifstream in(fs::path(PARTERRA_SOURCE_DIR) / relative);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

} // namespace

TEST(RunConfig, DefaultsAreTheDocumentedOnes) {
  const RunConfig c;
  EXPECT_EQ(c.ranks, 0);
  EXPECT_EQ(c.mode, Mode::Single);
  EXPECT_EQ(c.compositor, "auto");
  EXPECT_EQ(c.benchmark, "none");
  EXPECT_EQ(c.path, "turn");
  EXPECT_EQ(c.frames, 60);
  EXPECT_EQ(c.width, 1280);
  EXPECT_EQ(c.height, 1024);
  EXPECT_EQ(c.threshold, 1.0);
  EXPECT_EQ(c.triangleBudget, 0);
  EXPECT_EQ(c.ramBudget, 512u << 20);
  EXPECT_EQ(c.gpuBudget, 1u << 30);
  EXPECT_EQ(c.uploadBudget, 16u << 20);
  EXPECT_EQ(c.primeBudget, 8u << 20);
  EXPECT_EQ(c.meshes, "adaptive");
  EXPECT_EQ(c.storage, "none");
  EXPECT_FALSE(c.roi);
  EXPECT_EQ(c.codec, "none");
  EXPECT_FALSE(c.lossy);
  EXPECT_FALSE(c.complete);
  EXPECT_EQ(c.balancer, "static");
  EXPECT_TRUE(c.slowdown.empty());
  EXPECT_FALSE(c.waitForTiles);
  EXPECT_FALSE(c.rankColours);
  EXPECT_EQ(c.gl, "auto");
  EXPECT_EQ(c.gpu, -1); // local-rank
  EXPECT_EQ(c.every, 1);
  EXPECT_EQ(c.linkBandwidth, 115e6);
  EXPECT_EQ(c.linkLatency, 50e-6);
  EXPECT_TRUE(checkRunConfig(c, 1).ok());

  auto empty = parseRunConfig("# nothing set\n", "empty.toml");
  ASSERT_TRUE(empty.ok()) << empty.error();
  EXPECT_EQ(*empty, RunConfig{});
}

TEST(RunConfig, EveryKeySetsItsField) {
  auto parsed = parseRunConfig(kEveryKey, "every.toml");
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  const RunConfig& c = *parsed;
  EXPECT_EQ(c.ranks, 4);
  EXPECT_EQ(c.mode, Mode::Hybrid);
  EXPECT_EQ(c.groups, 2);
  EXPECT_EQ(c.compositor, "binary-swap");
  EXPECT_EQ(c.benchmark, "no-render");
  EXPECT_TRUE(c.roi);
  EXPECT_EQ(c.codec, "auto");
  EXPECT_TRUE(c.lossy);
  EXPECT_EQ(c.path, "scenarios/paths/coast-pass.toml");
  EXPECT_EQ(c.frames, 120);
  EXPECT_EQ(c.width, 1920);
  EXPECT_EQ(c.height, 1080);
  EXPECT_EQ(c.threshold, 2.5);
  EXPECT_EQ(c.triangleBudget, 3000000);
  EXPECT_EQ(c.ramBudget, 2ull << 30);
  EXPECT_EQ(c.gpuBudget, 768ull << 20);
  EXPECT_EQ(c.uploadBudget, 8ull << 20);
  EXPECT_EQ(c.primeBudget, 0u);
  EXPECT_EQ(c.meshes, "full");
  EXPECT_EQ(c.storage, "hdd");
  EXPECT_TRUE(c.complete);
  EXPECT_EQ(c.every, 0);
  EXPECT_EQ(c.linkBandwidth, 125e6); // 1 Gbit/s nominal
  EXPECT_EQ(c.linkLatency, 120e-6);
  EXPECT_EQ(c.balancer, "cache-aware");
  EXPECT_EQ(c.slowdown, (std::vector<double>{1, 2, 1, 1.5}));
  EXPECT_EQ(c.tileParts, 4);
  EXPECT_TRUE(c.waitForTiles);
  EXPECT_TRUE(c.rankColours);
  EXPECT_TRUE(c.recordSet);
  EXPECT_EQ(c.gl, "egl");
  EXPECT_EQ(c.gpu, 3);
  // complete and wait_for_tiles exclude each other; the rest checks out.
  RunConfig checkable = c;
  checkable.waitForTiles = false;
  EXPECT_TRUE(checkRunConfig(checkable, 4).ok());

  // The test covers every key the parser knows.
  EXPECT_EQ(kEveryFlag.size(), runConfigKeys().size());
}

TEST(RunConfig, FlagsSetTheSameFieldsAsTheFile) {
  RunConfig fromFlags;
  for (const auto& key : runConfigKeys()) {
    const auto flag = kEveryFlag.find(std::string(key.key));
    ASSERT_NE(flag, kEveryFlag.end()) << "no flag value for " << key.key;
    auto set = setRunConfigField(fromFlags, key.key, flag->second);
    EXPECT_TRUE(set.ok()) << set.error();
  }
  auto fromFile = parseRunConfig(kEveryKey, "every.toml");
  ASSERT_TRUE(fromFile.ok()) << fromFile.error();
  EXPECT_EQ(fromFlags, *fromFile);
}

TEST(RunConfig, FlagsRefuseWhatTheFileRefusesAndLeaveTheConfigUnchanged) {
  RunConfig c;
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"render.frames", "0"},
      {"render.frames", "60.0"},
      {"render.frames", "sixty"},
      {"render.size", "1280x0"},
      {"render.threshold", "inf"},
      {"render.threshold", "-1"},
      {"render.ram_budget", "512X"},
      {"render.complete", "yes"},
      {"mode", "sort-middle"},
      {"link.bandwidth", "115e6"},
      {"link.latency_us", "nan"},
      {"ranks", "-1"},
      {"gl", "glx"},
      {"gpu", "-1"},
      {"gpu", "first"},
      {"gpu", "4096"},
  };
  for (const auto& [key, text] : bad) {
    auto set = setRunConfigField(c, key, text);
    ASSERT_FALSE(set.ok()) << key << " = " << text;
    expectErrorNames(set.error(), {key + ": expected", text});
    EXPECT_EQ(c, RunConfig{}) << key;
  }
  auto unknown = setRunConfigField(c, "render.frams", "3");
  ASSERT_FALSE(unknown.ok());
  expectErrorNames(unknown.error(), {"unknown key render.frams", "render.frames", "link.latency_us"});
}

TEST(RunConfig, FormattedConfigParsesBackToItself) {
  auto every = parseRunConfig(kEveryKey, "every.toml");
  ASSERT_TRUE(every.ok()) << every.error();
  RunConfig odd = *every;
  odd.ramBudget = 65537 * 1024 + 3; // not a whole number of K
  odd.linkBandwidth = 123456789.5;
  odd.threshold = 0.1;
  odd.path = "paths/with \"quotes\"\tand tab.toml";
  for (const RunConfig& c : {RunConfig{}, *every, odd}) {
    const std::string text = formatRunConfig(c);
    auto back = parseRunConfig(text, "formatted.toml");
    ASSERT_TRUE(back.ok()) << back.error() << "\n" << text;
    EXPECT_EQ(*back, c) << text;
  }
  EXPECT_TRUE(contains(formatRunConfig(RunConfig{}), "bandwidth = \"115MB/s\"")) << formatRunConfig(RunConfig{});
  EXPECT_TRUE(contains(formatRunConfig(RunConfig{}), "latency_us = 50.0")) << formatRunConfig(RunConfig{});
}

TEST(RunConfig, FileOverridesTheBaseAndKeepsWhatItDoesNotSet) {
  RunConfig base;
  base.frames = 10;
  base.width = 640;
  base.storage = "network";
  auto parsed = parseRunConfig("[render]\nframes = 20\n", "over.toml", base);
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  EXPECT_EQ(parsed->frames, 20); // the file over the base
  EXPECT_EQ(parsed->width, 640); // the base where the file is silent
  EXPECT_EQ(parsed->storage, "network");
  EXPECT_EQ(parsed->height, 1024); // the default where neither sets it

  // Flags after the file: defaults < file < flags.
  RunConfig run = *parsed;
  ASSERT_TRUE(setRunConfigField(run, "render.frames", "30").ok());
  EXPECT_EQ(run.frames, 30);
  EXPECT_EQ(run.width, 640);
}

TEST(RunConfig, LoadsAFileOverTheBase) {
  const ScratchDir dir;
  std::ofstream(dir / "run.toml") << "mode = \"sort-first\"\nranks = 2\n";
  RunConfig base;
  base.every = 5;
  auto loaded = loadRunConfig(dir / "run.toml", base);
  ASSERT_TRUE(loaded.ok()) << loaded.error();
  EXPECT_EQ(loaded->mode, Mode::SortFirst);
  EXPECT_EQ(loaded->ranks, 2);
  EXPECT_EQ(loaded->every, 5);
}

// ---- Bad values: each names the file, the line and column, the key and what was expected.

struct BadValue {
  const char* name;
  std::string toml;
  std::vector<std::string> expected; // parts of the message
};

class RunConfigBadValue : public ::testing::TestWithParam<BadValue> {};

TEST_P(RunConfigBadValue, IsRefusedNamingFileLineKeyAndExpectation) {
  expectErrorNames(parseError(GetParam().toml, "bad.toml"), GetParam().expected);
}

INSTANTIATE_TEST_SUITE_P(
    RunConfig, RunConfigBadValue,
    ::testing::Values(
        // Unknown keys and tables, with the valid ones.
        BadValue{"UnknownKeyInTable",
                 "[render]\nframs = 3\n",
                 {"bad.toml:2:1: unknown key render.frams", "valid keys in [render]: path, frames, size"}},
        BadValue{"UnknownTopLevelKey",
                 "\nrank = 3\n",
                 {"bad.toml:2:1: unknown key rank",
                  "ranks, mode, groups, compositor, benchmark, roi, codec, lossy, balancer, "
                  "fill_weight, fill, measured_costs, tile_parts, slowdown, gl, gpu; tables: [render], [link]"}},
        BadValue{"UnknownTable",
                 "[linkk]\nbandwidth = \"1Gbit/s\"\n",
                 {"bad.toml:1:2: unknown table [linkk] (valid tables: [render], [link])"}},
        BadValue{"UnknownSubTable", "[render.extra]\n", {"bad.toml:1:9: unknown table [render.extra]"}},
        BadValue{"UnknownQuotedKeyIsEscaped", "\"a\\nb\" = 1\n", {"bad.toml:1:1: unknown key \"a\\x0ab\""}},
        // Wrong types.
        BadValue{"StringForInteger",
                 "[render]\nframes = \"60\"\n",
                 {"bad.toml:2:10: render.frames: expected an integer in 1..1000000, got \"60\""}},
        BadValue{"FloatForInteger", "[render]\nframes = 60.0\n", {"bad.toml:2:10: render.frames", "got 60.0"}},
        BadValue{"IntegerForName", "mode = 1\n", {"bad.toml:1:8: mode: expected one of single, sort-first, sort-last"}},
        BadValue{"TableForValue", "[mode]\n", {"bad.toml:1:1: mode: expected one of", "got a table"}},
        BadValue{"ValueForTable", "render = 3\n", {"bad.toml:1:10: render: expected a table [render], got 3"}},
        BadValue{"ArrayOfTables", "[[link]]\n", {"bad.toml:", "link: expected a table [link], got an array"}},
        BadValue{"StringForBoolean",
                 "[render]\ncomplete = \"yes\"\n",
                 {"bad.toml:2:12: render.complete: expected true or false, got \"yes\""}},
        BadValue{"DateForNumber", "[render]\nthreshold = 1979-05-27\n", {"render.threshold", "got a date"}},
        BadValue{"NumberForRate",
                 "[link]\nbandwidth = 115000000\n",
                 {"bad.toml:2:13: link.bandwidth: expected a rate with a unit", "got 115000000"}},
        // Non-finite and out-of-range numbers.
        BadValue{"InfiniteThreshold",
                 "[render]\nthreshold = inf\n",
                 {"bad.toml:2:13: render.threshold: expected a finite number of pixels", "got inf"}},
        BadValue{"NanThreshold", "[render]\nthreshold = nan\n", {"render.threshold", "got nan"}},
        BadValue{"NegativeThreshold", "[render]\nthreshold = -0.5\n", {"render.threshold", "in 0..", "got -0.5"}},
        BadValue{"NegativeLatency", "[link]\nlatency_us = -1\n", {"bad.toml:2:14: link.latency_us", "got -1"}},
        BadValue{"InfiniteLatency", "[link]\nlatency_us = -inf\n", {"link.latency_us", "got -inf"}},
        BadValue{"NoFrames", "[render]\nframes = 0\n", {"render.frames: expected an integer in 1..1000000, got 0"}},
        BadValue{"NegativeEvery", "[render]\nevery = -1\n", {"render.every: expected an integer in 0..", "got -1"}},
        BadValue{"NegativeRanks", "ranks = -2\n", {"bad.toml:1:9: ranks: expected an integer in 0..4096"}},
        BadValue{"NegativeFillWeight",
                 "fill_weight = -0.1\n",
                 {"bad.toml:1:15: fill_weight: expected \"auto\" or a finite number of triangles per pixel in 0..1000, "
                  "got -0.1"}},
        BadValue{"HugeTriangleBudget", "[render]\ntriangle_budget = 9223372036854775807\n", {"render.triangle_budget"}},
        BadValue{"ZeroWidth",
                 "[render]\nsize = \"0x1024\"\n",
                 {"bad.toml:2:8: render.size: expected WIDTHxHEIGHT, each in 1..16384", "got \"0x1024\""}},
        BadValue{"TooTall", "[render]\nsize = \"1280x16385\"\n", {"render.size", "got \"1280x16385\""}},
        BadValue{"SizeOverflow", "[render]\nsize = \"99999999999999999999x1\"\n", {"render.size"}},
        BadValue{"SizeWithoutX", "[render]\nsize = \"1280*1024\"\n", {"render.size"}},
        BadValue{"SizeAsNumber", "[render]\nsize = 1280\n", {"render.size", "got 1280"}},
        BadValue{"EmptyPath", "[render]\npath = \"\"\n", {"bad.toml:2:8: render.path", "got \"\""}},
        BadValue{"ZeroBandwidth", "[link]\nbandwidth = \"0MB/s\"\n", {"link.bandwidth", "above 0"}},
        BadValue{"NegativeBandwidth", "[link]\nbandwidth = \"-1Gbit/s\"\n", {"link.bandwidth", "got \"-1Gbit/s\""}},
        BadValue{"InfiniteBandwidth", "[link]\nbandwidth = \"inf MB/s\"\n", {"link.bandwidth"}},
        BadValue{"AmbiguousBandwidthUnit", "[link]\nbandwidth = \"115mb/s\"\n", {"link.bandwidth", "got \"115mb/s\""}},
        BadValue{"BandwidthWithoutUnit", "[link]\nbandwidth = \"115\"\n", {"link.bandwidth"}},
        // Budgets: sane bounds, malformed sizes, overflow.
        BadValue{"BudgetTooSmall",
                 "[render]\nram_budget = \"1K\"\n",
                 {"bad.toml:2:14: render.ram_budget: expected a byte size in 64K..1T", "got \"1K\""}},
        BadValue{"BudgetTooLarge", "[render]\ngpu_budget = \"2T\"\n", {"render.gpu_budget", "got \"2T\""}},
        BadValue{"BudgetNegative", "[render]\nupload_budget = -1\n", {"render.upload_budget", "got -1"}},
        BadValue{"BudgetOverflow", "[render]\nram_budget = \"18446744073709551616\"\n", {"render.ram_budget"}},
        BadValue{"BudgetOverflowWithUnit", "[render]\nram_budget = \"20000000000G\"\n", {"render.ram_budget"}},
        BadValue{"BudgetUnknownUnit", "[render]\nram_budget = \"512X\"\n", {"render.ram_budget", "got \"512X\""}},
        BadValue{"BudgetHex", "[render]\nram_budget = \"0x100000\"\n", {"render.ram_budget"}},
        BadValue{"BudgetExponent", "[render]\nram_budget = \"1e9\"\n", {"render.ram_budget"}},
        BadValue{"BudgetLeadingSpace", "[render]\nram_budget = \" 512M\"\n", {"render.ram_budget"}},
        BadValue{"BudgetFractionOfAByte", "[render]\nram_budget = \"100000.5\"\n", {"render.ram_budget"}},
        // Unknown names, with the valid ones.
        BadValue{
            "UnknownMode",
            "mode = \"sort-middle\"\n",
            {"bad.toml:1:8: mode: expected one of single, sort-first, sort-last, hybrid, auto, got \"sort-middle\""}},
        BadValue{"UnknownCompositor",
                 "compositor = \"tree\"\n",
                 {"compositor: expected one of serial, direct-send, binary-swap, radix-k, auto, got \"tree\""}},
        BadValue{"UnknownBenchmark",
                 "benchmark = \"fast\"\n",
                 {"benchmark: expected one of none, no-render, transmit-only"}},
        BadValue{"UnknownStorage",
                 "[render]\nstorage = \"ssd\"\n",
                 {"bad.toml:2:11: render.storage: expected one of none, hdd, network, got \"ssd\""}},
        // Malformed TOML.
        BadValue{"UnclosedTable", "ranks = 2\n[render\n", {"bad.toml:2:", "malformed TOML"}},
        BadValue{"DuplicateKey", "ranks = 2\nranks = 3\n", {"bad.toml:2:", "malformed TOML"}},
        BadValue{"IntegerOverflow", "ranks = 99999999999999999999\n", {"bad.toml:1:", "malformed TOML"}},
        BadValue{"InvalidUtf8", "path = \"\xff\xfe\"\n", {"bad.toml:1:9: byte 0xFF is not ASCII"}},
        // Found by fuzzing: toml++ 3.3.0 reaches __builtin_unreachable on U+00E9 where whitespace may be.
        // Found by fuzzing: toml++ 3.3.0 asserted on it in Debug builds.
        BadValue{"EmptyTableHeader", "ranks = 2\n[\n", {"bad.toml:2:2:", "malformed TOML"}},
        BadValue{"NonAsciiWhereWhitespaceMayBe", "ranks = 2 \xc3\xa9\n", {"bad.toml:1:11: byte 0xC3 is not ASCII"}},
        BadValue{"NulByte", std::string("ranks = 1\n\0\n", 12), {"bad.toml"}}),
    [](const ::testing::TestParamInfo<BadValue>& param) { return std::string(param.param.name); });

TEST(RunConfig, ReportsEveryProblemInFileOrder) {
  const std::string error = parseError("[render]\nframes = 0\nsize = \"1x\"\n[link]\nlatency_us = -1\n", "many.toml");
  const auto frames = error.find("many.toml:2:");
  const auto size = error.find("many.toml:3:");
  const auto latency = error.find("many.toml:5:");
  ASSERT_NE(frames, std::string::npos) << error;
  ASSERT_NE(size, std::string::npos) << error;
  ASSERT_NE(latency, std::string::npos) << error;
  EXPECT_LT(frames, size);
  EXPECT_LT(size, latency);

  std::string manyUnknown;
  for (int i = 0; i < 50; ++i) {
    manyUnknown += "key" + std::to_string(i) + " = 1\n";
  }
  expectErrorNames(parseError(manyUnknown, "unknown.toml"), {"unknown.toml: and 30 more problems"});
}

// ---- Files

TEST(RunConfig, RefusesAMissingFile) {
  const ScratchDir dir;
  auto missing = loadRunConfig(dir / "nothing.toml");
  ASSERT_FALSE(missing.ok());
  expectErrorNames(missing.error(), {"nothing.toml: no such file"});
  std::ofstream(dir / "plain") << "ranks = 1\n";
  auto underAFile = loadRunConfig(dir / "plain/run.toml");
  ASSERT_FALSE(underAFile.ok());
  expectErrorNames(underAFile.error(), {"plain/run.toml"});
}

TEST(RunConfig, RefusesADirectory) {
  const ScratchDir dir;
  fs::create_directory(dir / "configs.toml");
  auto loaded = loadRunConfig(dir / "configs.toml");
  ASSERT_FALSE(loaded.ok());
  expectErrorNames(loaded.error(), {"configs.toml: is a directory"});
}

TEST(RunConfig, RefusesAnUnreadableFile) {
  const ScratchDir dir;
  const std::string path = dir / "secret.toml";
  std::ofstream(path) << "ranks = 1\n";
  fs::permissions(path, fs::perms::none);
  if (std::ifstream(path).good()) {
    GTEST_SKIP() << "running with permission to read any file (root)";
  }
  auto loaded = loadRunConfig(path);
  ASSERT_FALSE(loaded.ok());
  expectErrorNames(loaded.error(), {"secret.toml: cannot read"});
}

TEST(RunConfig, RefusesAFileThatIsNotRegular) {
  const ScratchDir dir;
  const std::string fifo = dir / "fifo.toml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto loaded = loadRunConfig(fifo); // a FIFO would block on open: refused before
  ASSERT_FALSE(loaded.ok());
  expectErrorNames(loaded.error(), {"fifo.toml: not a regular file"});
}

TEST(RunConfig, RefusesAnAbsurdlyLargeFile) {
  const ScratchDir dir;
  const std::string path = dir / "huge.toml";
  {
    std::ofstream out(path);
    const std::string comment = "# " + std::string(1021, 'x') + "\n"; // 1 KiB a line
    for (std::size_t i = 0; i <= kMaxRunConfigBytes / comment.size(); ++i) {
      out << comment;
    }
  }
  ASSERT_GT(fs::file_size(path), kMaxRunConfigBytes);
  auto loaded = loadRunConfig(path);
  ASSERT_FALSE(loaded.ok());
  expectErrorNames(loaded.error(), {"huge.toml: ", "over the 1 MiB limit"});

  auto text = parseRunConfig(std::string(kMaxRunConfigBytes + 1, '\n'), "huge text");
  ASSERT_FALSE(text.ok());
  expectErrorNames(text.error(), {"huge text: ", "over the 1 MiB limit"});
}

TEST(RunConfig, MalformedFileNamesItsPathAndLine) {
  const ScratchDir dir;
  std::ofstream(dir / "broken.toml") << "ranks = 2\n\n[render\nframes = 3\n";
  auto loaded = loadRunConfig(dir / "broken.toml");
  ASSERT_FALSE(loaded.ok());
  expectErrorNames(loaded.error(), {dir / "broken.toml:3:", "malformed TOML"});
}

// ---- Units

TEST(RunConfig, ByteSizesArePowersOf1024InAnySpelling) {
  const std::vector<std::pair<std::string, std::uint64_t>> good = {
      {"512M", 512ull << 20},  {"512m", 512ull << 20}, {"512MB", 512ull << 20}, {"512MiB", 512ull << 20},
      {"512 M", 512ull << 20}, {"2GB", 2ull << 30},    {"1.5G", 3ull << 29},    {"64K", 64ull << 10},
      {"64kb", 64ull << 10},   {"1T", 1ull << 40},     {"65536", 65536},        {"0.25M", 256ull << 10},
  };
  for (const auto& [text, bytes] : good) {
    RunConfig c;
    auto set = setRunConfigField(c, "render.ram_budget", text);
    ASSERT_TRUE(set.ok()) << text << ": " << set.error();
    EXPECT_EQ(c.ramBudget, bytes) << text;
  }
  auto integer = parseRunConfig("[render]\nram_budget = 1048576\n", "int.toml");
  ASSERT_TRUE(integer.ok()) << integer.error();
  EXPECT_EQ(integer->ramBudget, 1u << 20);
}

TEST(RunConfig, RatesNeedAUnitAndBitsAreNominal) {
  const std::vector<std::pair<std::string, double>> good = {
      {"115MB/s", 115e6}, {"1Gbit/s", 125e6}, {"1gbit", 125e6}, {"100 Mbit/s", 12.5e6},
      {"2.5GB/s", 2.5e9}, {"1GiB/s", 0x1p30}, {"800kB/s", 8e5}, {"10Gbit", 1.25e9},
  };
  for (const auto& [text, rate] : good) {
    RunConfig c;
    auto set = setRunConfigField(c, "link.bandwidth", text);
    ASSERT_TRUE(set.ok()) << text << ": " << set.error();
    EXPECT_EQ(c.linkBandwidth, rate) << text;
  }
}

TEST(RunConfig, ModeNamesRoundTrip) {
  for (const Mode m : {Mode::Single, Mode::SortFirst, Mode::SortLast}) {
    auto parsed = parseMode(modeName(m));
    ASSERT_TRUE(parsed.ok()) << parsed.error();
    EXPECT_EQ(*parsed, m);
  }
  auto bad = parseMode("Sort-Last");
  ASSERT_FALSE(bad.ok());
  expectErrorNames(bad.error(), {"\"Sort-Last\"", "single, sort-first, sort-last"});
}

// ---- checkRunConfig

TEST(RunConfig, RankCountMustMatchTheLaunch) {
  RunConfig c;
  c.mode = Mode::SortLast;
  c.ranks = 4;
  EXPECT_TRUE(checkRunConfig(c, 4).ok());
  auto mismatch = checkRunConfig(c, 3);
  ASSERT_FALSE(mismatch.ok());
  expectErrorNames(mismatch.error(), {"ranks = 4", "written for 4 ranks", "launched on 3 ranks"});

  c.ranks = 0; // any
  for (const int n : {2, 3, 5, 7}) {
    auto any = checkRunConfig(c, n);
    EXPECT_TRUE(any.ok()) << n << ": " << any.error();
  }
  auto none = checkRunConfig(c, 0);
  ASSERT_FALSE(none.ok());
  expectErrorNames(none.error(), {"launched on 0 ranks"});
}

TEST(RunConfig, SingleModeRunsOnOneRankAndSortModesOnAny) {
  RunConfig single;
  auto singleOnThree = checkRunConfig(single, 3);
  ASSERT_FALSE(singleOnThree.ok());
  expectErrorNames(singleOnThree.error(), {"mode = \"single\" runs on 1 rank", "launched on 3 ranks"});

  for (const Mode m : {Mode::SortFirst, Mode::SortLast}) {
    RunConfig c;
    c.mode = m;
    for (const int n : {1, 2, 3, 5, 6}) {
      auto check = checkRunConfig(c, n);
      EXPECT_TRUE(check.ok()) << modeName(m) << " on " << n << ": " << check.error();
    }
  }
}

TEST(RunConfig, TileIsCutOnlyInSortLastAndIntoAtMost64Parts) {
  RunConfig sortFirst;
  sortFirst.mode = Mode::SortFirst;
  sortFirst.tileParts = 4;
  auto cut = checkRunConfig(sortFirst, 2);
  ASSERT_FALSE(cut.ok());
  expectErrorNames(cut.error(), {"tile_parts = 4", "sort-first"});
  RunConfig sortLast = sortFirst;
  sortLast.mode = Mode::SortLast;
  EXPECT_TRUE(checkRunConfig(sortLast, 2).ok());
  sortLast.tileParts = 1; // whole tiles
  EXPECT_TRUE(checkRunConfig(sortLast, 2).ok());
  expectErrorNames(parseError("tile_parts = 0\n", "bad.toml"), {"bad.toml:1:14: tile_parts", "1..64"});
  expectErrorNames(parseError("tile_parts = 65\n", "bad.toml"), {"bad.toml:1:14: tile_parts", "1..64"});
  // The bound is the one frameOf clamps to.
  EXPECT_TRUE(parseRunConfig("tile_parts = " + std::to_string(loadbalance::kMaxTileParts) + "\n", "max.toml").ok());
  EXPECT_FALSE(
      parseRunConfig("tile_parts = " + std::to_string(loadbalance::kMaxTileParts + 1) + "\n", "max.toml").ok());
}

TEST(RunConfig, CompositorAndBenchmarkNeedAModeThatUsesThem) {
  RunConfig sortFirst;
  sortFirst.mode = Mode::SortFirst;
  sortFirst.compositor = "binary-swap";
  auto compositor = checkRunConfig(sortFirst, 2);
  ASSERT_FALSE(compositor.ok());
  expectErrorNames(compositor.error(), {"compositor = \"binary-swap\" applies to sort-last and hybrid only"});

  RunConfig single;
  single.benchmark = "transmit-only";
  auto benchmark = checkRunConfig(single, 1);
  ASSERT_FALSE(benchmark.ok());
  expectErrorNames(benchmark.error(), {"benchmark = \"transmit-only\"", "mode = \"single\""});

  sortFirst.compositor = "auto";
  sortFirst.benchmark = "no-render";
  EXPECT_TRUE(checkRunConfig(sortFirst, 2).ok());
}

TEST(RunConfig, HybridGroupsMustDivideTheRanksAndNeedHybrid) {
  RunConfig hybrid;
  hybrid.mode = Mode::Hybrid;
  for (const auto& [groups, ranks] : {std::pair{2, 3}, std::pair{4, 2}, std::pair{3, 8}, std::pair{5, 7}}) {
    hybrid.groups = groups;
    auto check = checkRunConfig(hybrid, ranks);
    ASSERT_FALSE(check.ok()) << groups << " groups, " << ranks << " ranks";
    expectErrorNames(check.error(), {"groups = " + std::to_string(groups), "divides the rank count",
                                     "launched on " + std::to_string(ranks) + " ranks"});
  }
  for (const auto& [groups, ranks] : {std::pair{1, 3}, std::pair{3, 3}, std::pair{2, 4}, std::pair{3, 6}}) {
    hybrid.groups = groups;
    EXPECT_TRUE(checkRunConfig(hybrid, ranks).ok()) << groups << " groups, " << ranks << " ranks";
  }
  // 0: the divisor nearest the rank count's square root, ties to fewer groups.
  hybrid.groups = 0;
  for (const auto& [ranks, groups] :
       {std::pair{1, 1}, std::pair{2, 1}, std::pair{3, 1}, std::pair{4, 2}, std::pair{6, 2}, std::pair{8, 2},
        std::pair{9, 3}, std::pair{12, 3}, std::pair{16, 4}, std::pair{7, 1}}) {
    EXPECT_EQ(app::effectiveGroups(hybrid, ranks), groups) << ranks << " ranks";
    EXPECT_TRUE(checkRunConfig(hybrid, ranks).ok()) << ranks << " ranks";
  }
  RunConfig sortLast;
  sortLast.mode = Mode::SortLast;
  sortLast.groups = 2;
  auto check = checkRunConfig(sortLast, 4);
  ASSERT_FALSE(check.ok());
  expectErrorNames(check.error(), {"groups = 2 groups the ranks of mode = \"hybrid\"", "mode = \"sort-last\""});
  EXPECT_EQ(app::effectiveGroups(sortLast, 4), 1);
  RunConfig automatic;
  automatic.mode = Mode::Auto;
  EXPECT_TRUE(checkRunConfig(automatic, 5).ok());
  automatic.groups = 2;
  auto picked = checkRunConfig(automatic, 4);
  ASSERT_FALSE(picked.ok());
  expectErrorNames(picked.error(), {"groups = 2: mode = \"auto\" picks the groups itself"});
}

TEST(RunConfig, RoiAndCodecsNeedAModeThatSendsPixels) {
  RunConfig single;
  single.roi = true;
  single.codec = "lz4";
  auto check = checkRunConfig(single, 1);
  ASSERT_FALSE(check.ok());
  expectErrorNames(check.error(), {"roi = true applies to sort-first and sort-last", "codec = \"lz4\" applies"});

  RunConfig fixedLossy;
  fixedLossy.mode = Mode::SortLast;
  fixedLossy.codec = "zstd";
  fixedLossy.lossy = true;
  auto lossy = checkRunConfig(fixedLossy, 3);
  ASSERT_FALSE(lossy.ok());
  expectErrorNames(lossy.error(), {"lossy = true", "codec = \"zstd\" is fixed"});

  fixedLossy.codec = "auto";
  fixedLossy.roi = true;
  EXPECT_TRUE(checkRunConfig(fixedLossy, 3).ok());
}

TEST(RunConfig, CheckRefusesFieldsSetOutOfRangeInCode) {
  RunConfig c;
  c.frames = 0;
  c.height = 20000;
  c.threshold = std::numeric_limits<double>::quiet_NaN();
  c.ramBudget = 0;
  c.linkBandwidth = -1;
  c.storage = "tape";
  c.mode = static_cast<Mode>(7);
  auto check = checkRunConfig(c, 1);
  ASSERT_FALSE(check.ok());
  expectErrorNames(check.error(),
                   {"render.frames: expected", "render.size: expected", "render.threshold: expected",
                    "render.ram_budget: expected", "link.bandwidth: expected",
                    "render.storage: expected one of none, hdd, network, got \"tape\"", "mode: expected one of"});
}

// ---- The shipped configurations and the documentation

// configs/N-rank.MODE[.GxS][.TAG...].toml: the name says the rank count, the
// mode (hybrid: then G groups of S ranks) and the compositor (ds, bs, rk,
// serial; none: auto). A new tag goes into
// doc/configs.md and this table.
const std::map<std::string, std::string> kCompositorTags = {
    {"ds", "direct-send"}, {"bs", "binary-swap"}, {"rk", "radix-k"}, {"serial", "serial"}};
// lb-NAME: balancer = NAME (lb-time: time-based, lb-lod: lod-aware, lb-cache: cache-aware).
const std::map<std::string, std::string> kBalancerTags = {
    {"lb-time", "time-based"}, {"lb-lod", "lod-aware"}, {"lb-cache", "cache-aware"}};

std::vector<std::string> shippedConfigs() {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(fs::path(PARTERRA_SOURCE_DIR) / "configs")) {
    if (entry.path().extension() == ".toml") {
      names.push_back(entry.path().filename().string());
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

class ShippedConfig : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedConfig, ParsesAndItsNameMatchesItsContent) {
  const std::string name = GetParam();
  auto loaded = loadRunConfig((fs::path(PARTERRA_SOURCE_DIR) / "configs" / name).string());
  ASSERT_TRUE(loaded.ok()) << loaded.error();
  const RunConfig& c = *loaded;

  std::vector<std::string> parts;
  std::stringstream stem(fs::path(name).stem().string());
  for (std::string part; std::getline(stem, part, '.');) {
    parts.push_back(part);
  }
  ASSERT_GE(parts.size(), 2u) << name << ": expected N-rank.MODE[.COMPOSITOR].toml";
  EXPECT_EQ(parts[0], std::to_string(c.ranks) + "-rank") << name << ": ranks = " << c.ranks;
  EXPECT_EQ(parts[1], modeName(c.mode)) << name;
  std::string compositor = "auto";
  std::string codec = "none";
  bool roi = false;
  std::string balancer = "static";
  const auto codecs = parallel::codecNames();
  std::size_t first = 2;
  if (c.mode == Mode::Hybrid) {
    ASSERT_GE(parts.size(), 3u) << name << ": expected N-rank.hybrid.GxS[...].toml";
    EXPECT_EQ(parts[2], std::to_string(c.groups) + "x" + std::to_string(c.groups > 0 ? c.ranks / c.groups : 0))
        << name << ": groups = " << c.groups;
    first = 3;
  }
  for (std::size_t i = first; i < parts.size(); ++i) {
    if (const auto lb = kBalancerTags.find(parts[i]); lb != kBalancerTags.end()) {
      EXPECT_EQ(balancer, "static") << name << ": two balancer tags";
      balancer = lb->second;
      continue;
    }
    if (parts[i] == "roi") {
      EXPECT_FALSE(roi) << name << ": two roi tags";
      roi = true;
      continue;
    }
    if (parts[i] == "auto" || std::find(codecs.begin(), codecs.end(), parts[i]) != codecs.end()) {
      EXPECT_EQ(codec, "none") << name << ": two codec tags";
      codec = parts[i];
      continue;
    }
    const auto tag = kCompositorTags.find(parts[i]);
    ASSERT_NE(tag, kCompositorTags.end()) << name << ": unknown tag \"" << parts[i] << "\" (doc/configs.md)";
    EXPECT_EQ(compositor, "auto") << name << ": two compositor tags";
    compositor = tag->second;
  }
  EXPECT_EQ(c.compositor, compositor) << name;
  EXPECT_EQ(c.codec, codec) << name;
  EXPECT_EQ(c.roi, roi) << name;
  EXPECT_EQ(c.balancer, balancer) << name;
  auto check = checkRunConfig(c, c.ranks);
  EXPECT_TRUE(check.ok()) << name << ": " << check.error();
}

INSTANTIATE_TEST_SUITE_P(RunConfig, ShippedConfig, ::testing::ValuesIn(shippedConfigs()),
                         [](const ::testing::TestParamInfo<std::string>& param) {
                           std::string id = fs::path(param.param).stem().string();
                           std::replace_if(
                               id.begin(), id.end(),
                               [](char ch) { return !std::isalnum(static_cast<unsigned char>(ch)); }, '_');
                           return "C" + id;
                         });

TEST(RunConfig, TheTopologiesAskedForAreShipped) {
  const auto shipped = shippedConfigs();
  for (const char* name :
       {"1-rank.single.toml", "2-rank.sort-first.toml", "2-rank.sort-last.ds.toml", "3-rank.sort-last.bs.toml",
        "4-rank.sort-first.toml", "4-rank.sort-last.ds.toml", "5-rank.sort-last.serial.toml", "6-rank.sort-first.toml",
        "6-rank.sort-last.ds.toml", "6-rank.sort-last.bs.toml"}) {
    EXPECT_NE(std::find(shipped.begin(), shipped.end(), name), shipped.end()) << name;
  }
}

// A name key takes each of `names` into `field`, and refuses `bad` listing them all.
template <typename Names>
void expectTheNamesAndOnlyThem(std::string_view key, const Names& names, std::string_view bad,
                               std::string RunConfig::*field) {
  for (const std::string_view name : names) {
    RunConfig c;
    EXPECT_TRUE(setRunConfigField(c, key, name).ok()) << name;
    EXPECT_EQ(c.*field, name);
  }
  RunConfig c;
  const auto refused = setRunConfigField(c, key, bad);
  ASSERT_FALSE(refused.ok());
  for (const std::string_view name : names) {
    EXPECT_TRUE(contains(refused.error(), std::string(name))) << refused.error();
  }
}

TEST(RunConfig, CodecNamesAreTheCodecsAndAuto) {
  auto names = parallel::codecNames();
  names.emplace_back("auto");
  expectTheNamesAndOnlyThem("codec", names, "jpeg", &RunConfig::codec);
}

TEST(RunConfig, EveryKeyIsDocumented) {
  const std::string doc = sourceFile("doc/configs.md");
  ASSERT_FALSE(doc.empty()) << "doc/configs.md missing";
  for (const auto& key : runConfigKeys()) {
    EXPECT_TRUE(contains(doc, "`" + std::string(key.key) + "`")) << key.key << " is not in doc/configs.md";
  }
}

// `c` is accepted with the balancers that cost tiles, and refused with the
// others, naming `key` and saying why.
void expectOnlyForTheBalancersThatCostTiles(RunConfig c, int ranks, const std::string& key) {
  for (const std::string b : {"lod-aware", "cache-aware"}) {
    c.balancer = b;
    EXPECT_TRUE(checkRunConfig(c, ranks).ok()) << b;
  }
  for (const std::string b : {"static", "time-based"}) {
    c.balancer = b;
    auto check = checkRunConfig(c, ranks);
    ASSERT_FALSE(check.ok()) << b;
    expectErrorNames(check.error(), {key, "balancer = \"" + b + "\" does not cost tiles"});
  }
}

TEST(RunConfig, FillWeightIsTheBalancersDefaultAndOnlyForTheBalancersThatCostTiles) {
  EXPECT_EQ(RunConfig{}.fillWeight, loadbalance::BalancerOptions{}.fillWeight);
  RunConfig c;
  c.mode = Mode::SortLast;
  c.fillWeight = 0.5;
  expectOnlyForTheBalancersThatCostTiles(c, 3, "fill_weight");
}

TEST(RunConfig, FillIsMeasuredOnlyForTheBalancersThatCostTiles) {
  EXPECT_EQ(RunConfig{}.fill, "footprint");
  RunConfig c;
  c.mode = Mode::SortFirst;
  c.fill = "fragments";
  expectOnlyForTheBalancersThatCostTiles(c, 2, "fill = \"fragments\"");
  expectErrorNames(parseError("fill = \"pixels\"\n", "bad.toml"), {"bad.toml:1:8: fill", "footprint", "fragments"});
}

TEST(RunConfig, MeasuredCostsAreTheBalancersDefaultAndOnlyForTheBalancersThatCostTiles) {
  EXPECT_EQ(RunConfig{}.measuredCosts, loadbalance::BalancerOptions{}.measuredCosts);
  RunConfig c;
  c.mode = Mode::SortLast;
  c.measuredCosts = false;
  expectOnlyForTheBalancersThatCostTiles(c, 3, "measured_costs = false");
}

TEST(RunConfig, BalancerNamesAreTheLoadBalancersOwn) {
  expectTheNamesAndOnlyThem("balancer", loadbalance::balancerNames(), "equalizer", &RunConfig::balancer);
}

TEST(RunConfig, GlNamesAreTheContextBackends) {
  std::vector<std::string_view> names;
  for (const auto api :
       {terrain::gl::ContextApi::OsMesa, terrain::gl::ContextApi::Egl, terrain::gl::ContextApi::Auto}) {
    names.push_back(terrain::gl::contextApiName(api));
    EXPECT_TRUE(terrain::gl::parseContextApi(names.back()).ok());
  }
  expectTheNamesAndOnlyThem("gl", names, "glx", &RunConfig::gl);
}

TEST(RunConfig, GpuIsLocalRankOrAnIndex) {
  auto c = parseRunConfig("gpu = \"local-rank\"\n", "gpu.toml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->gpu, -1);
  c = parseRunConfig("gpu = 2\n", "gpu.toml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->gpu, 2);
  for (const char* bad : {"gpu = -1\n", "gpu = 1.5\n", "gpu = true\n", "gpu = 99999\n"}) {
    const auto r = parseRunConfig(bad, "gpu.toml");
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_TRUE(contains(r.error(), "local-rank")) << r.error();
  }
  // A GPU index with the CPU context is a mistake said, not ignored.
  RunConfig osmesa;
  osmesa.gl = "osmesa";
  osmesa.gpu = 1;
  const auto checked = checkRunConfig(osmesa, 1);
  ASSERT_FALSE(checked.ok());
  EXPECT_TRUE(contains(checked.error(), "gl = \"osmesa\"")) << checked.error();
}

TEST(RunConfig, SlowdownIsCheckedPairByPair) {
  RunConfig c;
  ASSERT_TRUE(setRunConfigField(c, "slowdown", "2:3").ok());
  EXPECT_EQ(c.slowdown, (std::vector<double>{1, 1, 3}));
  ASSERT_TRUE(setRunConfigField(c, "slowdown", "").ok());
  EXPECT_TRUE(c.slowdown.empty());
  for (const char* bad : {"1", "1:", ":2", "1:0.5", "1:nan", "1:inf", "1:2,1:3", "-1:2", "a:2", "1:2x", "99999:2",
                          "1:101", "1:2,", ",1:2", "1:2,,2:3", ","}) {
    RunConfig d;
    d.slowdown = {1, 4};
    const auto r = setRunConfigField(d, "slowdown", bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_TRUE(contains(r.error(), "RANK:FACTOR")) << r.error();
    EXPECT_EQ(d.slowdown, (std::vector<double>{1, 4})) << "unchanged on error";
  }
  // The round trip through the file keeps the factors.
  c.slowdown = {1, 2.5, 1, 1.25};
  c.mode = Mode::SortLast;
  auto back = parseRunConfig(formatRunConfig(c), "round.toml");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->slowdown, c.slowdown);
}

TEST(RunConfig, BalancingKeysNeedRanksToBalance) {
  RunConfig single;
  single.balancer = "lod-aware";
  single.rankColours = true;
  single.slowdown = {2};
  const auto r = checkRunConfig(single, 1);
  ASSERT_FALSE(r.ok());
  expectErrorNames(r.error(), {"balancer = \"lod-aware\"", "rank_colours = true", "slowdown names rank 0"});

  RunConfig tooFew;
  tooFew.mode = Mode::SortFirst;
  tooFew.slowdown = {1, 1, 1, 2};
  const auto few = checkRunConfig(tooFew, 3);
  ASSERT_FALSE(few.ok());
  expectErrorNames(few.error(), {"slowdown names rank 3", "launched on 3 ranks"});

  RunConfig both;
  both.mode = Mode::SortLast;
  both.complete = true;
  both.waitForTiles = true;
  const auto b = checkRunConfig(both, 2);
  ASSERT_FALSE(b.ok());
  expectErrorNames(b.error(), {"render.wait_for_tiles", "render.complete"});
}

// One viewport limit, checked up front for every mode: at most 16384 per
// side and 64 Mi pixels (16384x4100 was taken, then failed at compositing
// after the first frame).
TEST(RunConfig, TheViewportLimitIsOneAndCheckedUpFront) {
  for (const char* good : {"16384x4096", "8192x8192", "1x16384", "1280x1024"}) {
    RunConfig c;
    EXPECT_TRUE(setRunConfigField(c, "render.size", good).ok()) << good;
  }
  for (const char* bad : {"16384x4100", "8193x8192", "16384x16384"}) {
    RunConfig c;
    const auto r = setRunConfigField(c, "render.size", bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_TRUE(contains(r.error(), std::string(bad) + " is ")) << r.error();
    EXPECT_TRUE(contains(r.error(), "more than the 67108864")) << r.error();
    EXPECT_EQ(c.width, RunConfig{}.width) << "unchanged on error";
  }
  // A configuration built in code (the viewer's --width/--height) meets the same check.
  for (const Mode mode : {Mode::Single, Mode::SortFirst, Mode::SortLast}) {
    RunConfig c;
    c.mode = mode;
    c.width = 16384;
    c.height = 4100;
    const auto checked = checkRunConfig(c, mode == Mode::Single ? 1 : 3);
    ASSERT_FALSE(checked.ok());
    EXPECT_TRUE(contains(checked.error(), "16384x4100 is 67174400 pixels")) << checked.error();
  }
}
