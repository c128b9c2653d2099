// The store validator on damaged copies of a small synthetic store: every
// damage is an error that names the file and what was expected, never a
// crash, a hang or an exception.

#include <datatools/Synth.h>
#include <datatools/Tiler.h>
#include <terrain/StoreFormat.h>
#include <terrain/TileStore.h>

#include "TestSupport.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <iterator>
#include <limits>
#include <sys/stat.h>
#include <unistd.h>

using namespace parterra::test;
using namespace terrain;

namespace {

using nlohmann::json;

class StoreValidationTest : public ::testing::Test {
protected:
  // One store for the suite (257^2 samples in 64-cell tiles: 3 levels, 21 tiles); each test damages a copy.
  static void SetUpTestSuite() {
    // Not a ScratchDir: there is no current test yet to name it.
    source_ =
        std::filesystem::path(::testing::TempDir()) / ("parterra-StoreValidationTest-" + std::to_string(::getpid()));
    std::filesystem::remove_all(source_);
    std::filesystem::create_directories(source_);
    datatools::SynthOptions o;
    o.size = 257;
    ASSERT_TRUE(datatools::synthesize((source_ / "dem.tif").string(), o, {}).ok());
    auto built = datatools::buildStore({(source_ / "dem.tif").string()}, (source_ / "store").string(), {}, {});
    ASSERT_TRUE(built.ok()) << built.error();
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    std::filesystem::remove_all(source_, ec);
  }

  void SetUp() override {
    ASSERT_TRUE(std::filesystem::exists(source_ / "store" / kManifestFile)) << "the suite's store was not built";
    std::filesystem::copy(source_ / "store", store_, std::filesystem::copy_options::recursive);
  }

  std::string file(const char* name) const { return store_ + "/" + name; }

  // Rewrites manifest.json through `edit`.
  void editManifest(const std::function<void(json&)>& edit) const {
    std::ifstream in(file(kManifestFile));
    json j = json::parse(in);
    edit(j);
    std::ofstream(file(kManifestFile), std::ios::trunc) << j.dump(2);
  }
  // Rewrites tiles.idx through `edit`, with a valid checksum: what the reader must catch is the content.
  void editIndex(const std::function<void(std::vector<TileEntry>&)>& edit) const {
    std::ifstream in(file(kIndexFile), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto entries = decodeIndex(bytes, "index");
    ASSERT_TRUE(entries.ok()) << entries.error();
    edit(*entries);
    std::vector<std::uint8_t> out;
    encodeIndex(*entries, out);
    std::ofstream(file(kIndexFile), std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size()));
  }
  // The open's error, which must mention every one of `parts`.
  void expectRefused(const std::vector<std::string>& parts) const {
    auto opened = TileStore::open(store_);
    ASSERT_FALSE(opened.ok()) << "a damaged store opened";
    for (const auto& part : parts) {
      EXPECT_NE(opened.error().find(part), std::string::npos) << "expected '" << part << "' in: " << opened.error();
    }
  }
  void replaceWith(const char* name, const std::function<void(const std::string&)>& make) const {
    std::filesystem::remove(file(name));
    make(file(name));
  }

  static std::filesystem::path source_;
  ScratchDir dir_;
  std::string store_ = dir_ / "store";
};

std::filesystem::path StoreValidationTest::source_;

void makeDirectory(const std::string& path) { std::filesystem::create_directory(path); }
void linkToDevZero(const std::string& path) { std::filesystem::create_symlink("/dev/zero", path); }

} // namespace

TEST_F(StoreValidationTest, TheIntactStoreOpens) {
  auto s = TileStore::open(store_);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->grid().levels, 3);
  EXPECT_EQ(s->manifest().levelStats.size(), 3u);
  EXPECT_TRUE(s->read(s->entries().back().key).ok());
}

TEST_F(StoreValidationTest, ManifestThatIsADirectoryIsRefused) {
  replaceWith(kManifestFile, makeDirectory);
  expectRefused({"manifest.json: not a regular file (a directory)"});
}

TEST_F(StoreValidationTest, ManifestLinkedToDevZeroIsRefused) {
  replaceWith(kManifestFile, linkToDevZero);
  expectRefused({"manifest.json: not a regular file (a device)"});
}

TEST_F(StoreValidationTest, ManifestThatIsAFifoIsRefusedWithoutBlocking) {
  replaceWith(kManifestFile, [](const std::string& p) { ASSERT_EQ(::mkfifo(p.c_str(), 0600), 0); });
  auto opening = std::async(std::launch::async, [this] { return TileStore::open(store_); });
  if (opening.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    // Unblock the reader so that the test ends, then fail.
    const int writer = ::open(file(kManifestFile).c_str(), O_WRONLY);
    if (writer >= 0) {
      ::close(writer);
    }
    opening.wait();
    FAIL() << "open() blocked on a FIFO";
  }
  auto opened = opening.get();
  ASSERT_FALSE(opened.ok());
  EXPECT_NE(opened.error().find("manifest.json: not a regular file (a FIFO)"), std::string::npos) << opened.error();
}

TEST_F(StoreValidationTest, OversizeManifestIsRefusedBeforeItIsRead) {
  std::filesystem::resize_file(file(kManifestFile), (std::uint64_t{16} << 20) + 1);
  expectRefused({"manifest.json: 16777217 bytes, over the 16777216 bytes"});
}

TEST_F(StoreValidationTest, EmptyLevelStatsAreRefused) {
  editManifest([](json& j) { j["level_stats"] = json::array(); });
  expectRefused({"manifest.json: level_stats has 0 entries, expected 3 (one per level)"});
}

TEST_F(StoreValidationTest, LevelStatsShorterThanTheLevelsAreRefused) {
  editManifest([](json& j) { j["level_stats"].erase(2); });
  expectRefused({"manifest.json: level_stats has 2 entries, expected 3 (one per level)"});
}

TEST_F(StoreValidationTest, LevelStatsThatDoNotMatchTheGridAreRefused) {
  editManifest([](json& j) { j["level_stats"][1]["tiles_xy"] = {9, 9}; });
  expectRefused({"manifest.json: level_stats[1].tiles_xy is 9x9, expected 2x2"});
}

TEST_F(StoreValidationTest, NullInLevelStatsIsRefusedNamingTheKey) {
  // What a NaN written by a JSON library becomes.
  editManifest([](json& j) { j["level_stats"][1]["spacing"] = nullptr; });
  expectRefused({"manifest.json: key level_stats[1].spacing: expected a finite number, got null"});
}

TEST_F(StoreValidationTest, NullSpacingIsRefusedNamingTheKey) {
  editManifest([](json& j) { j["spacing"] = nullptr; });
  expectRefused({"manifest.json: key spacing: expected a finite number, got null"});
}

TEST_F(StoreValidationTest, NonFiniteNumberIsRefused) {
  editManifest([](json& j) { j["height_scale"] = std::numeric_limits<double>::infinity(); });
  expectRefused({"manifest.json: key height_scale: expected a finite number"});
}

// Found by parterra-store-fuzz: finite fields that place the samples nowhere.
TEST_F(StoreValidationTest, GeoreferenceThatPlacesNoSampleIsRefusedNamingTheKey) {
  const std::vector<std::pair<std::function<void(json&)>, std::string>> bad = {
      {[](json& j) { j["geotransform"][5] = -2.7e296; }, "place sample 0, 0 at"},
      {[](json& j) { j["geotransform"][1] = 0.0; }, "collapse the samples"},
      {[](json& j) { j["linear_unit"] = 0.0; }, "linear_unit is 0"},
      {[](json& j) { j["height_scale"] = 0.0; }, "height_scale is 0"},
      {[](json& j) { j["metric_bounds"][0] = 1e7; }, "metric_bounds is not"},
      {[](json& j) { j["level_stats"][0]["max_height"] = -5000.0; }, "level_stats[0] heights"},
  };
  for (const auto& [edit, expected] : bad) {
    editManifest(edit);
    expectRefused({"manifest.json", expected});
    std::filesystem::copy_file(source_ / "store" / kManifestFile, file(kManifestFile),
                               std::filesystem::copy_options::overwrite_existing);
  }
}

TEST_F(StoreValidationTest, MissingRequiredKeyIsRefusedNamingIt) {
  editManifest([](json& j) { j.erase("tile_size"); });
  expectRefused({"manifest.json: key tile_size: missing"});
}

TEST_F(StoreValidationTest, StringForANumberIsRefusedNamingTheKey) {
  editManifest([](json& j) { j["width"] = "257"; });
  expectRefused({"manifest.json: key width: expected an integer", "got string \"257\""});
}

TEST_F(StoreValidationTest, WrongTypesDeepInTheManifestAreRefusedNamingTheKey) {
  editManifest([](json& j) { j["level_stats"][0]["samples"] = "many"; });
  expectRefused({"manifest.json: key level_stats[0].samples: expected an array of 2 values, got string"});
  editManifest([](json& j) { j["format"] = 5; });
  expectRefused({"manifest.json: \"format\" is not \"parterra-tile-store\""});
}

TEST_F(StoreValidationTest, IndexThatIsADirectoryIsRefused) {
  replaceWith(kIndexFile, makeDirectory);
  expectRefused({"tiles.idx: not a regular file (a directory)"});
}

TEST_F(StoreValidationTest, IndexLinkedToDevZeroIsRefused) {
  replaceWith(kIndexFile, linkToDevZero);
  expectRefused({"tiles.idx: not a regular file (a device)"});
}

TEST_F(StoreValidationTest, TruncatedIndexIsRefusedWithTheSizeExpected) {
  const auto size = std::filesystem::file_size(file(kIndexFile));
  std::filesystem::resize_file(file(kIndexFile), size - 1);
  // 24 header bytes and 21 entries of 48.
  expectRefused({"tiles.idx: " + std::to_string(size - 1) + " bytes, expected 1032", "21 entries"});
}

TEST_F(StoreValidationTest, IndexWithOneEntryTooManyIsRefused) {
  editIndex([](std::vector<TileEntry>& entries) { entries.push_back(entries.back()); });
  expectRefused({"tiles.idx: 1080 bytes, expected 1032"});
}

TEST_F(StoreValidationTest, StoredSizeOfFourGibibytesIsRefusedAtOpen) {
  editIndex([](std::vector<TileEntry>& entries) { entries[3].storedBytes = 0xFFFFFFFFu; });
  expectRefused({"tiles.idx: entry 3", "stored size of 4294967295 bytes, over the", "zstd tile of 65^2 int16"});
  const auto verify = runTile("verify " + quote(store_));
  EXPECT_NE(verify.exitCode, 0) << verify.output;
  EXPECT_NE(verify.output.find("stored size of 4294967295 bytes"), std::string::npos) << verify.output;
}

TEST_F(StoreValidationTest, OffsetBeyondAnyPackOfTheGridIsRefusedAtOpen) {
  editIndex([](std::vector<TileEntry>& entries) { entries[2].offset = std::uint64_t{1} << 63; });
  expectRefused({"tiles.idx: entry 2", "offset 9223372036854775808 outside"});
}

TEST_F(StoreValidationTest, EntryPastTheEndOfThePackFailsThatTileNamingIt) {
  // As a truncated pack would: the store opens, the tile fails alone.
  const auto packBytes = std::filesystem::file_size(file(kPackFile));
  TileKey victim;
  editIndex([&](std::vector<TileEntry>& entries) {
    entries.back().offset = packBytes - 1;
    victim = entries.back().key;
  });
  auto s = TileStore::open(store_);
  ASSERT_TRUE(s.ok()) << s.error();
  auto tile = s->read(victim);
  ASSERT_FALSE(tile.ok());
  EXPECT_NE(tile.error().find("tile " + victim.str()), std::string::npos) << tile.error();
  EXPECT_NE(tile.error().find("outside the pack"), std::string::npos) << tile.error();
  EXPECT_TRUE(s->read(s->entries().front().key).ok());
  const auto verify = runTile("verify " + quote(store_));
  EXPECT_NE(verify.exitCode, 0) << verify.output;
  EXPECT_NE(verify.output.find("tile " + victim.str()), std::string::npos) << verify.output;
}

TEST_F(StoreValidationTest, DamagedPayloadFailsTheTileNamingIt) {
  auto s = TileStore::open(store_);
  ASSERT_TRUE(s.ok()) << s.error();
  const TileEntry victim = s->entries()[5];
  {
    std::fstream pack(file(kPackFile), std::ios::in | std::ios::out | std::ios::binary);
    pack.seekp(static_cast<std::streamoff>(victim.offset + victim.storedBytes / 2));
    const std::string junk(16, '\x5a');
    pack.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  auto tile = s->read(victim.key);
  ASSERT_FALSE(tile.ok());
  EXPECT_NE(tile.error().find("store " + store_ + ", tile " + victim.key.str()), std::string::npos) << tile.error();
  EXPECT_TRUE(s->read(s->entries()[4].key).ok());
}

TEST_F(StoreValidationTest, RenderingADamagedRootSaysSoAndFails) {
  // The root is what every view draws first: damaged, the frames lack it,
  // and the run says so as an error (not only as warnings) and exits 1.
  auto s = TileStore::open(store_);
  ASSERT_TRUE(s.ok()) << s.error();
  const TileEntry* root = s->find(TileKey{0, 0, 0});
  ASSERT_NE(root, nullptr);
  {
    std::fstream pack(file(kPackFile), std::ios::in | std::ios::out | std::ios::binary);
    pack.seekp(static_cast<std::streamoff>(root->offset + root->storedBytes / 2));
    const std::string junk(16, '\x5a');
    pack.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  const auto r = runCommand(std::string(PARTERRA_RENDER_EXE) + " " + quote(store_) +
                            " --frames 2 --size 160x128 --every 0 -o " + quote(dir_ / "frames"));
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("warning: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("tile " + root->key.str()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("error: 1 tile read(s) failed"), std::string::npos) << r.output;
}

TEST_F(StoreValidationTest, ToolsReportShortLevelStatsWithoutCrashing) {
  editManifest([](json& j) { j["level_stats"].erase(2); });
  const std::vector<CommandResult> runs = {
      runCommand(std::string(PARTERRA_RENDER_EXE) + " " + quote(store_) + " --select-only --frames 2"),
      runTile("verify " + quote(store_)),
      runTile("export --level 0 " + quote(store_) + " " + quote(dir_ / "root.tif")),
  };
  for (const auto& r : runs) {
    EXPECT_GT(r.exitCode, 0) << "expected a failing exit, not a signal: " << r.output;
    EXPECT_NE(r.output.find("manifest.json: level_stats has 2 entries, expected 3"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("terminate called"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("Segmentation"), std::string::npos) << r.output;
  }
}
