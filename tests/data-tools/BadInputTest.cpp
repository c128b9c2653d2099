// Bad input through the CLI: a clear error naming the file, a non-zero exit,
// and nothing half-written.

#include <datatools/DemSource.h>
#include <terrain/Process.h>
#include <terrain/TileStore.h>

#include "RasterFiles.h"
#include "TestSupport.h"

#include <cpl_vsi.h>

#include <nlohmann/json.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <utility>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

using namespace parterra::test;

namespace {

void copyPrefix(const std::string& from, const std::string& to, std::size_t bytes) {
  std::ifstream in(from, std::ios::binary);
  std::vector<char> buf(bytes);
  in.read(buf.data(), static_cast<std::streamsize>(bytes));
  std::ofstream out(to, std::ios::binary);
  out.write(buf.data(), in.gcount());
}

void expectFailure(const CommandResult& r, const std::vector<std::string>& mentions) {
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("error"), std::string::npos) << r.output;
  for (const auto& m : mentions) {
    EXPECT_NE(r.output.find(m), std::string::npos) << "expected '" << m << "' in: " << r.output;
  }
}

// Only the inputs remain: no store, no temporary directory.
void expectOnly(const ScratchDir& dir, std::vector<std::string> names) {
  std::sort(names.begin(), names.end());
  EXPECT_EQ(dir.list(), names);
}

std::string buildCommand(const std::vector<std::string>& inputs, const std::string& out) {
  std::string cmd = "build";
  for (const auto& i : inputs) {
    cmd += " " + quote(i);
  }
  return cmd + " -o " + quote(out);
}

// A damaged copy of the N57E011 store.
std::string makeStore(const ScratchDir& dir, const std::string& name) {
  const std::string src = (dataDir() / "srtm/N57E011.hgt").string();
  const auto r = runTile(buildCommand({src}, dir / name));
  EXPECT_EQ(r.exitCode, 0) << r.output;
  return dir / name;
}

// Rewrites the version in a store's manifest; false if it is not the current one.
bool setManifestVersion(const std::string& store, int version) {
  std::ifstream in(store + "/manifest.json");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string current = "\"version\": " + std::to_string(terrain::kFormatVersion);
  const auto at = text.find(current);
  if (at == std::string::npos) {
    return false;
  }
  text.replace(at, current.size(), "\"version\": " + std::to_string(version));
  std::ofstream(store + "/manifest.json") << text;
  return true;
}

} // namespace

TEST(BadInput, TruncatedHgtIsRefused) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N27E086.hgt");
  ScratchDir dir;
  copyPrefix(hgt, dir / "N27E086.hgt", 1'000'000);
  const auto r = runTile(buildCommand({dir / "N27E086.hgt"}, dir / "out"));
  expectFailure(r, {"N27E086.hgt"});
  expectOnly(dir, {"N27E086.hgt"});
}

TEST(BadInput, TextFileNamedTifIsRefused) {
  ScratchDir dir;
  std::ofstream(dir / "elevation.tif") << "this is not a GeoTIFF\n";
  const auto r = runTile(buildCommand({dir / "elevation.tif"}, dir / "out"));
  expectFailure(r, {"elevation.tif", "not a raster GDAL can read"});
  expectOnly(dir, {"elevation.tif"});
}

TEST(BadInput, MissingInputIsRefused) {
  ScratchDir dir;
  const auto r = runTile(buildCommand({dir / "nothing.hgt"}, dir / "out"));
  expectFailure(r, {"nothing.hgt", "does not exist, expected a raster file"});
  expectOnly(dir, {});
}

// Messages say what was found where something else was expected.
TEST(BadInput, ADirectoryOrFifoAsInputIsNamedForWhatItIs) {
  ScratchDir dir;
  std::filesystem::create_directories(dir / "folder.tif");
  const auto folder = runTile(buildCommand({dir / "folder.tif"}, dir / "out"));
  expectFailure(folder, {"folder.tif", "is a directory, expected a raster file"});
  ASSERT_EQ(::mkfifo((dir / "pipe.hgt").c_str(), 0600), 0);
  const auto fifo = runTile(buildCommand({dir / "pipe.hgt"}, dir / "out"));
  expectFailure(fifo, {"pipe.hgt", "is a FIFO, expected a raster file"});
  expectOnly(dir, {"folder.tif", "pipe.hgt"});
}

TEST(BadInput, AFileGivenAsAStoreIsNamedForWhatItIs) {
  ScratchDir dir;
  std::ofstream(dir / "notes.txt") << "not a store\n";
  for (const std::string sub : {"info", "verify"}) {
    const auto r = runTile(sub + " " + quote(dir / "notes.txt"));
    expectFailure(r, {"notes.txt", "not a tile store: is a regular file, expected a store directory"});
  }
  expectOnly(dir, {"notes.txt"});
}

TEST(BadInput, AnOutputUnderAFileSaysItsParentIsAFile) {
  ScratchDir dir;
  std::ofstream(dir / "plain") << "x\n";
  Raster r;
  r.width = r.height = 65;
  r.values.assign(65 * 65, 100.0);
  r.geoTransform = {10.0, 1.0 / 1200, 0, 50.0, 0, -1.0 / 1200};
  ASSERT_TRUE(writeRaster(dir / "flat.tif", r, GDT_Int16, 4326));
  const auto out = runTile(buildCommand({dir / "flat.tif"}, dir / "plain" + "/sub.store"));
  expectFailure(out, {"sub.store", "its parent", "plain is a regular file (expected a directory)"});
  expectOnly(dir, {"plain", "flat.tif"});
}

TEST(BadInput, AnUnknownSubcommandIsNamedWithTheValidOnes) {
  const auto r = runTile("frobnicate x");
  expectFailure(r, {"unknown subcommand 'frobnicate'", "build, info, verify, export, export-mesh, relief, synth"});
}

TEST(BadInput, AllVoidRasterIsRefusedAndLeavesNoStore) {
  ScratchDir dir;
  Raster r;
  r.width = r.height = 300;
  r.values.assign(300 * 300, -32768.0);
  r.nodata = -32768;
  r.geoTransform = {10.0, 1.0 / 1200, 0, 50.0, 0, -1.0 / 1200};
  ASSERT_TRUE(writeRaster(dir / "void.tif", r, GDT_Int16, 4326, true));
  const auto out = runTile(buildCommand({dir / "void.tif"}, dir / "out"));
  expectFailure(out, {"all void"});
  expectOnly(dir, {"void.tif"});
}

TEST(BadInput, MosaicWithAGapIsRefused) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(alps, "srtm/N46E008.tif");
  ScratchDir dir;
  const auto r = runTile(buildCommand({west, alps}, dir / "out"));
  expectFailure(r, {"gap", "N49W124.tif", "N46E008.tif"});
  expectOnly(dir, {});
}

TEST(BadInput, MosaicOfDifferentResolutionsIsRefused) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(east, "srtm/N49W123.tif");
  ScratchDir dir;
  Raster coarse = readRaster(east);
  Raster half;
  half.width = half.height = 601;
  half.geoTransform = coarse.geoTransform;
  half.geoTransform[1] *= 2;
  half.geoTransform[5] *= 2;
  for (int y = 0; y < 601; ++y) {
    for (int x = 0; x < 601; ++x) {
      half.values.push_back(coarse.at(2 * x, 2 * y));
    }
  }
  ASSERT_TRUE(writeRaster(dir / "coarse.tif", half, GDT_Int16, 4326));
  const auto r = runTile(buildCommand({west, dir / "coarse.tif"}, dir / "out"));
  expectFailure(r, {"coarse.tif", "resolution"});
  expectOnly(dir, {"coarse.tif"});
}

TEST(BadInput, MosaicOfDifferentCrsIsRefused) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  ScratchDir dir;
  Raster utm;
  utm.width = utm.height = 64;
  utm.values.assign(64 * 64, 5.0);
  utm.geoTransform = {500000, 30, 0, 5500000, 0, -30};
  ASSERT_TRUE(writeRaster(dir / "utm.tif", utm, GDT_Int16, 32610));
  const auto r = runTile(buildCommand({west, dir / "utm.tif"}, dir / "out"));
  expectFailure(r, {"utm.tif", "CRS"});
  expectOnly(dir, {"utm.tif"});
}

TEST(BadInput, TruncatedGeoTiffIsRefusedWhileTiling) {
  PARTERRA_REQUIRE_DATA(tif, "srtm/N49W123.tif");
  ScratchDir dir;
  copyPrefix(tif, dir / "half.tif", 1'500'000); // the header opens; the strips run out
  const auto r = runTile(buildCommand({dir / "half.tif"}, dir / "out"));
  expectFailure(r, {"half.tif"});
  expectOnly(dir, {"half.tif"});
}

TEST(BadInput, VoidTooWideForTheBlocksIsRefusedAndOneBlockFillsIt) {
  PARTERRA_SKIP_MEMORY_BUDGET_UNDER_ASAN();
  ScratchDir dir;
  Raster r;
  r.width = r.height = 1025;
  for (int y = 0; y < 1025; ++y) {
    for (int x = 0; x < 1025; ++x) {
      const bool hole = x >= 300 && x < 700 && y >= 300 && y < 700; // crosses block edges
      r.values.push_back(hole ? -32768.0 : 100.0 + x * 0.5 + y * 0.25);
    }
  }
  r.nodata = -32768;
  r.geoTransform = {500000, 30, 0, 5300000, 0, -30};
  ASSERT_TRUE(writeRaster(dir / "hole.tif", r, GDT_Int16, 32610, true));
  const std::string cmd = buildCommand({dir / "hole.tif"}, dir / "out") + " --void-radius 16 --tile-size 64";
  expectFailure(runTile(cmd + " --memory 70M"), {"hole.tif", "--void-radius"});
  expectOnly(dir, {"hole.tif"});
  const auto whole = runTile(cmd + " --memory 1G");
  ASSERT_EQ(whole.exitCode, 0) << whole.output;
  EXPECT_NE(whole.output.find("(1 blocks)"), std::string::npos) << whole.output;
  EXPECT_EQ(runTile("verify " + quote(dir / "out")).exitCode, 0);
}

TEST(BadInput, FloatNoDataValuesAreVoidsNotSpikes) {
  ScratchDir dir;
  Raster r;
  r.width = r.height = 300;
  const double nodata = -3.4028234663852886e+38; // ArcGIS's float no-data, -FLT_MAX
  for (int y = 0; y < 300; ++y) {
    for (int x = 0; x < 300; ++x) {
      r.values.push_back(x >= 100 && x < 110 && y >= 50 && y < 70 ? nodata : 20.0 + 0.1 * x);
    }
  }
  r.values[150 * 300 + 150] = -std::numeric_limits<double>::infinity(); // no height either
  r.nodata = nodata;
  r.geoTransform = {500000, 30, 0, 5300000, 0, -30};
  ASSERT_TRUE(writeRaster(dir / "float.tif", r, GDT_Float32, 32610, true));
  const auto out = runTile(buildCommand({dir / "float.tif"}, dir / "store"));
  ASSERT_EQ(out.exitCode, 0) << out.output;
  auto s = terrain::TileStore::open(dir / "store");
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->manifest().filledVoids, 200u + 1u);
  EXPECT_GE(s->manifest().levelStats.back().minHeight, 20.0f);
  EXPECT_LE(s->manifest().levelStats.back().maxHeight, 20.0f + 0.1f * 299 + 1e-3f);
}

TEST(BadInput, MosaicWhoseOverlapDisagreesIsRefused) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(east, "srtm/N49W123.tif");
  ScratchDir dir;
  Raster edited = readRaster(east);
  for (int y = 100; y < 200; ++y) {
    if (edited.at(0, y) != edited.nodata) {
      edited.values[std::size_t(y) * edited.width] += 50; // the shared west column
    }
  }
  edited.hasNodata = true;
  ASSERT_TRUE(writeRaster(dir / "edited.tif", edited, GDT_Int16, 4326, true));
  const auto r = runTile(buildCommand({west, dir / "edited.tif"}, dir / "out"));
  expectFailure(r, {"edited.tif", "disagree"});
  expectOnly(dir, {"edited.tif"});
}

TEST(BadInput, UnreferencedRasterWithoutSpacingIsRefused) {
  PARTERRA_REQUIRE_DATA(ps, "puget_sound/ps_height_1k.png");
  ScratchDir dir;
  const auto r = runTile(buildCommand({ps}, dir / "out"));
  expectFailure(r, {"ps_height_1k.png", "--spacing"});
  expectOnly(dir, {});
}

TEST(BadInput, ExistingStoreIsOnlyReplacedWithForce) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  const auto again = runTile(buildCommand({hgt}, store));
  expectFailure(again, {"already exists", "--force"});
  const auto forced = runTile(buildCommand({hgt}, store) + " --force");
  EXPECT_EQ(forced.exitCode, 0) << forced.output;
  expectOnly(dir, {"store"});
  EXPECT_TRUE(terrain::TileStore::open(store).ok());
}

TEST(BadInput, TooSmallMemoryBudgetIsRefused) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const auto r = runTile(buildCommand({hgt}, dir / "out") + " --memory 8M");
  expectFailure(r, {"memory budget"});
  expectOnly(dir, {});
}

TEST(BadInput, CorruptedTileIsReportedByReaderVerifyAndExport) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  terrain::TileKey victim;
  {
    auto s = terrain::TileStore::open(store);
    ASSERT_TRUE(s.ok()) << s.error();
    const auto& e = s->entries().back(); // the root, written last
    victim = e.key;
    std::fstream pack(store + "/tiles.pack", std::ios::in | std::ios::out | std::ios::binary);
    pack.seekg(static_cast<std::streamoff>(e.offset + e.storedBytes / 2));
    char c = 0;
    pack.read(&c, 1);
    c = static_cast<char>(c ^ 0x40);
    pack.seekp(static_cast<std::streamoff>(e.offset + e.storedBytes / 2));
    pack.write(&c, 1);
  }
  auto s = terrain::TileStore::open(store);
  ASSERT_TRUE(s.ok());
  auto tile = s->read(victim);
  ASSERT_FALSE(tile.ok());
  EXPECT_NE(tile.error().find("tile " + victim.str()), std::string::npos) << tile.error();
  EXPECT_NE(tile.error().find(store), std::string::npos) << tile.error();

  const auto verify = runTile("verify " + quote(store));
  expectFailure(verify, {"tile " + victim.str()});
  const auto exported = runTile("export --level 0 " + quote(store) + " " + quote(dir / "root.tif"));
  expectFailure(exported, {"tile " + victim.str()});
  expectOnly(dir, {"store"});
}

TEST(BadInput, TruncatedPackIsReportedPerTile) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  std::filesystem::resize_file(store + "/tiles.pack", std::filesystem::file_size(store + "/tiles.pack") / 2);
  auto s = terrain::TileStore::open(store);
  ASSERT_TRUE(s.ok()) << s.error();
  auto last = s->read(s->entries().back().key);
  ASSERT_FALSE(last.ok());
  EXPECT_NE(last.error().find("truncated pack"), std::string::npos) << last.error();
  EXPECT_TRUE(s->read(s->entries().front().key).ok()); // the intact part still reads
  expectFailure(runTile("verify " + quote(store)), {"truncated pack"});
}

TEST(BadInput, StoreOfAnotherVersionOrWithoutIndexIsRefused) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  ASSERT_TRUE(setManifestVersion(store, 7));
  expectFailure(runTile("info " + quote(store)), {"manifest.json", "version 7"});
  const std::string second = makeStore(dir, "second");
  std::filesystem::remove(second + "/tiles.idx");
  expectFailure(runTile("info " + quote(second)), {"tiles.idx"});
  expectFailure(runTile("verify " + quote(dir / "nowhere")), {"nowhere"});
}

TEST(BadInput, VersionOneStoreIsStillReadWithWholeTileQuadrantErrors) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  // What a version 1 tiler wrote: version 1 everywhere, bytes 44-47 of each index entry reserved (0).
  ASSERT_TRUE(setManifestVersion(store, 1));
  std::vector<std::uint8_t> index;
  {
    std::ifstream in(store + "/tiles.idx", std::ios::binary);
    index.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ASSERT_GT(index.size(), terrain::kIndexHeaderBytes);
  auto entries = terrain::decodeIndex(index, "tiles.idx");
  ASSERT_TRUE(entries.ok()) << entries.error();
  for (auto& e : *entries) {
    e.quadrantError = {0, 0, 0, 0};
  }
  terrain::encodeIndex(*entries, index);
  index[8] = 1;
  std::ofstream(store + "/tiles.idx", std::ios::binary)
      .write(reinterpret_cast<const char*>(index.data()), static_cast<std::streamsize>(index.size()));
  {
    std::fstream pack(store + "/tiles.pack", std::ios::binary | std::ios::in | std::ios::out);
    pack.seekp(8);
    pack.put(1);
  }
  auto old = terrain::TileStore::open(store);
  ASSERT_TRUE(old.ok()) << old.error();
  EXPECT_EQ(old->manifest().version, 1);
  for (const auto& e : old->entries()) {
    for (int q = 0; q < 4; ++q) {
      ASSERT_EQ(e.quadrantErrorMetres(q), double(e.error)) << e.key.str();
    }
  }
  const auto verify = runTile("verify " + quote(store));
  EXPECT_EQ(verify.exitCode, 0) << verify.output;
}

TEST(BadInput, AbsurdManifestIsAnErrorNotACrash) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  std::ifstream in(store + "/manifest.json");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto edit = [&](const std::string& width, const std::string& tileSize, const std::string& levels) {
    std::string t = text;
    auto put = [&](const std::string& key, const std::string& value) {
      const auto at = t.find("\"" + key + "\": ");
      ASSERT_NE(at, std::string::npos) << key;
      const auto end = t.find_first_of(",\n", at);
      t.replace(at, end - at, "\"" + key + "\": " + value);
    };
    put("width", width);
    put("height", width);
    put("tile_size", tileSize);
    put("levels", levels);
    std::ofstream(store + "/manifest.json") << t;
  };
  edit("2000000000", "2", "31");
  expectFailure(runTile("info " + quote(store)), {"manifest.json"});
  edit("100000000", "2", "27"); // consistent, but the index cannot hold that many tiles
  expectFailure(runTile("info " + quote(store)), {"tiles.idx", "entries"});
}

TEST(BadInput, IndexPointingOutsideTheGridIsRefused) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  std::ifstream in(store + "/tiles.idx", std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  auto entries = terrain::decodeIndex(bytes, "idx");
  ASSERT_TRUE(entries.ok());
  (*entries)[3].key.x = 1000;
  terrain::encodeIndex(*entries, bytes);
  std::ofstream(store + "/tiles.idx", std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  auto s = terrain::TileStore::open(store);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("outside the store's grid"), std::string::npos) << s.error();
  // Reading a key outside the grid of a good store is an error value too.
  auto good = terrain::TileStore::open(makeStore(dir, "good"));
  ASSERT_TRUE(good.ok());
  auto r = good->read({0, 5, 5});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("index out of range"), std::string::npos) << r.error();
}

namespace {

// A side x side Float32 ramp, 20 + 0.1 x metres, in UTM 10N (epsg 0: unreferenced).
Raster ramp(int side) {
  Raster r;
  r.width = r.height = side;
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) {
      r.values.push_back(20.0 + 0.1 * x);
    }
  }
  r.geoTransform = {500000, 30, 0, 5300000, 0, -30};
  return r;
}

std::string manifestText(const std::string& store) {
  std::ifstream in(store + "/manifest.json");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

} // namespace

TEST(BadInput, OutOfRangeOptionValuesAreRefusedBeforeAnyOutput) {
  ScratchDir dir;
  ASSERT_TRUE(writeRaster(dir / "flat.tif", ramp(64), GDT_Float32, 0));
  const std::string build = buildCommand({dir / "flat.tif"}, dir / "out");
  const std::string store = quote(dir / "nostore");
  // {arguments, option named in the message}
  const std::vector<std::pair<std::string, std::string>> cases = {
      {build + " --spacing nan", "--spacing"},
      {build + " --spacing inf", "--spacing"},
      {build + " --spacing 0", "--spacing"},
      {build + " --spacing 1e-300", "--spacing"},
      {build + " --spacing -30", "--spacing"},
      {build + " --spacing 30 --height-scale nan", "--height-scale"},
      {build + " --spacing 30 --height-scale 0", "--height-scale"},
      {build + " --spacing 30 --height-scale 1e300", "--height-scale"},
      {build + " --spacing 30 --height-offset inf", "--height-offset"},
      {build + " --spacing 30 --height-offset nan", "--height-offset"},
      {build + " --spacing 30 --nodata 12abc", "--nodata"},
      {build + " --spacing 30 --threads 0", "--threads"},
      {build + " --spacing 30 --threads -1", "--threads"},
      {build + " --spacing 30 --void-radius 2147483647", "--void-radius"},
      {build + " --spacing 30 --void-radius 0", "--void-radius"},
      {build + " --spacing 30 --tile-size 0", "--tile-size"},
      {"export --level -1 " + store + " " + quote(dir / "level.tif"), "--level"},
      {"relief --level -1 " + store + " " + quote(dir / "relief.png"), "--level"},
      {"relief --max-side 0 " + store + " " + quote(dir / "relief.png"), "--max-side"},
      {"verify --threads 0 " + store, "--threads"},
      {"synth --size 0 " + quote(dir / "synth.tif"), "--size"},
      {"synth --spacing nan " + quote(dir / "synth.tif"), "--spacing"},
      {"synth --threads 0 " + quote(dir / "synth.tif"), "--threads"},
      {"synth --refine 0 " + quote(dir / "synth.tif"), "--refine"},
  };
  for (const auto& [args, option] : cases) {
    SCOPED_TRACE(args);
    expectFailure(runTile(args), {option + ": expected"});
    expectOnly(dir, {"flat.tif"});
  }
}

TEST(BadInput, UndeclaredFloatMaxBlockIsRefusedUnlessGivenAsNoData) {
  ScratchDir dir;
  Raster r = ramp(200);
  for (int y = 40; y < 50; ++y) {
    for (int x = 12; x < 20; ++x) {
      r.values[std::size_t(y) * 200 + x] = std::numeric_limits<float>::lowest(); // -FLT_MAX, no nodata tag
    }
  }
  ASSERT_TRUE(writeRaster(dir / "block.tif", r, GDT_Float32, 32610));
  const std::string cmd = buildCommand({dir / "block.tif"}, dir / "store");
  expectFailure(runTile(cmd), {"block.tif", "-3.4028235e+38", "column 12, row 40", "--nodata"});
  expectOnly(dir, {"block.tif"});

  const auto out = runTile(cmd + " --nodata -3.4028235e38");
  ASSERT_EQ(out.exitCode, 0) << out.output;
  auto s = terrain::TileStore::open(dir / "store");
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->manifest().filledVoids, 80u);
  EXPECT_GE(s->manifest().levelStats.back().minHeight, 20.0f);
  EXPECT_LE(s->manifest().levelStats.back().maxHeight, 20.0f + 0.1f * 199 + 1e-3f);
}

TEST(BadInput, InfiniteSamplesAreRefusedUnlessNoDataIsDeclared) {
  ScratchDir dir;
  Raster r = ramp(100);
  r.values[30 * 100 + 7] = std::numeric_limits<double>::infinity();
  ASSERT_TRUE(writeRaster(dir / "inf.tif", r, GDT_Float32, 32610));
  const std::string cmd = buildCommand({dir / "inf.tif"}, dir / "store");
  expectFailure(runTile(cmd), {"inf.tif", "inf", "column 7, row 30"});
  expectOnly(dir, {"inf.tif"});

  // With no-data declared, an infinity is a void like NaN, never a null in the manifest.
  const auto out = runTile(cmd + " --nodata -9999");
  ASSERT_EQ(out.exitCode, 0) << out.output;
  EXPECT_EQ(manifestText(dir / "store").find("null"), std::string::npos);
  auto s = terrain::TileStore::open(dir / "store");
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->manifest().filledVoids, 1u);
}

// A raster of NaN and infinities can be tiled: the refusal names the
// --nodata that declares the infinity (inf or -inf), which --nodata takes,
// where it named one that --nodata refused. NaN is always a void; any
// declared no-data value (nan too) makes infinities voids.
TEST(BadInput, NanAndInfiniteHeightsAreTiledWithTheNoDataTheRefusalNames) {
  ScratchDir dir;
  Raster r = ramp(100);
  r.values[10 * 100 + 4] = std::numeric_limits<double>::quiet_NaN();
  r.values[30 * 100 + 7] = -std::numeric_limits<double>::infinity();
  r.values[60 * 100 + 9] = std::numeric_limits<double>::infinity();
  ASSERT_TRUE(writeRaster(dir / "nan-inf.tif", r, GDT_Float32, 32610));
  const std::string cmd = buildCommand({dir / "nan-inf.tif"}, dir / "store");
  expectFailure(runTile(cmd), {"column 7, row 30", "(--nodata -inf)"});
  expectFailure(runTile(cmd + " --nodata infinity-ish"), {"--nodata", "expected a number (or inf, -inf, nan)"});
  expectOnly(dir, {"nan-inf.tif"});
  for (const char* declared : {"inf", "-inf", "nan"}) {
    const auto out = runTile(cmd + " --force --nodata " + declared);
    ASSERT_EQ(out.exitCode, 0) << declared << ": " << out.output;
    auto s = terrain::TileStore::open(dir / "store");
    ASSERT_TRUE(s.ok()) << s.error();
    EXPECT_EQ(s->manifest().filledVoids, 3u) << declared;
  }
}

TEST(BadInput, HeightsBeyondTwentyKilometresAfterScalingAreRefused) {
  ScratchDir dir;
  ASSERT_TRUE(writeRaster(dir / "ramp.tif", ramp(64), GDT_Float32, 32610));
  expectFailure(runTile(buildCommand({dir / "ramp.tif"}, dir / "store") + " --height-scale 1000"),
                {"ramp.tif", "not a plausible height"});
  expectOnly(dir, {"ramp.tif"});
}

TEST(BadInput, HeightOffsetAppliesWithoutHeightScale) {
  ScratchDir dir;
  ASSERT_TRUE(writeRaster(dir / "ramp.tif", ramp(64), GDT_Float32, 32610));
  const auto plain = runTile(buildCommand({dir / "ramp.tif"}, dir / "plain"));
  ASSERT_EQ(plain.exitCode, 0) << plain.output;
  const auto raised = runTile(buildCommand({dir / "ramp.tif"}, dir / "raised") + " --height-offset 5");
  ASSERT_EQ(raised.exitCode, 0) << raised.output;
  auto a = terrain::TileStore::open(dir / "plain");
  auto b = terrain::TileStore::open(dir / "raised");
  ASSERT_TRUE(a.ok()) << a.error();
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_DOUBLE_EQ(b->manifest().heightOffset, a->manifest().heightOffset + 5);
  EXPECT_DOUBLE_EQ(b->manifest().heightScale, a->manifest().heightScale);
  EXPECT_NEAR(b->manifest().levelStats.back().minHeight, a->manifest().levelStats.back().minHeight + 5, 1e-3);
  EXPECT_NEAR(b->manifest().levelStats.back().maxHeight, a->manifest().levelStats.back().maxHeight + 5, 1e-3);
}

// Interrupted runs leave nothing that looks like output.
TEST(BadInput, SigtermRemovesThePartialOutputAndSaysSo) {
  ScratchDir dir;
  const std::string out = dir / "big.tif";
  // synth 8193^2 writes for seconds: the signal lands while big.tif.partial exists.
  const auto r = runCommand("sh -c '" + std::string(PARTERRA_TILE_EXE) + " synth --size 8193 --seed 1 " + out +
                            " & pid=$!; i=0; while [ ! -e " + out + ".partial ] && [ $i -lt 600 ]; do sleep 0.05; " +
                            "i=$((i+1)); done; kill -TERM $pid; wait $pid; echo rc=$?'");
  EXPECT_NE(r.output.find("rc=143"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("interrupted (Terminated): removed " + out + ".partial"), std::string::npos) << r.output;
  expectOnly(dir, {});
}

TEST(BadInput, AStalePartialStoreOfADeadProcessIsRemovedByTheNextBuild) {
  ScratchDir dir;
  // The pid of a process that has exited: nothing runs under it now.
  const auto dead = runCommand("sh -c 'echo $$'");
  const std::string pid = dead.output.substr(0, dead.output.find_first_of("\r\n"));
  const std::string stale = dir / "out.store" + ".partial-" + pid;
  std::filesystem::create_directories(stale);
  std::ofstream(stale + "/tiles.pack") << "half a store";
  Raster r;
  r.width = r.height = 65;
  r.values.assign(65 * 65, 100.0);
  r.geoTransform = {10.0, 1.0 / 1200, 0, 50.0, 0, -1.0 / 1200};
  ASSERT_TRUE(writeRaster(dir / "flat.tif", r, GDT_Int16, 4326));
  const auto built = runTile(buildCommand({dir / "flat.tif"}, dir / "out.store"));
  ASSERT_EQ(built.exitCode, 0) << built.output;
  EXPECT_NE(built.output.find("removed " + stale + ", left by an earlier build whose process is gone"),
            std::string::npos)
      << built.output;
  expectOnly(dir, {"flat.tif", "out.store"});
}

// A full disk, as a file-size limit makes it (each write past it fails with
// EFBIG; SIGXFSZ ignored): relief reports the failed write and leaves no
// PNG, truncated or temporary, where stb's file writer used to report success.
TEST(BadInput, ReliefOnAFullDiskFailsAndLeavesNoPng) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  const std::string png = dir / "relief.png";
  const auto r = runCommand("sh -c \"trap '' XFSZ; ulimit -f 8; " + std::string(PARTERRA_TILE_EXE) + " relief " +
                            quote(store) + " " + quote(png) + "\"");
  expectFailure(r, {"relief.png", "write failed"});
  expectOnly(dir, {"store"});
  const auto ok = runTile("relief " + quote(store) + " " + quote(png));
  EXPECT_EQ(ok.exitCode, 0) << ok.output;
  expectOnly(dir, {"relief.png", "relief.png.aux.xml", "store"}); // the PNG's georeference beside it
}

// Past a file-size limit (ulimit -f) the tiler's writes fail with EFBIG
// where they are checked (it ignores SIGXFSZ; no "trap" here): the message a
// full disk gets and nothing left behind, never a death by signal (exit
// 153), wherever the limit falls: the pack's first tiles, its middle, the
// index.
TEST(BadInput, BuildPastAFileSizeLimitFailsWithTheFullDiskMessageAndLeavesNothing) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  for (const int blocks : {1, 64, 256}) { // of 512 bytes (dash): the pack is about 200 KiB
    const auto r = runCommand("sh -c \"ulimit -f " + std::to_string(blocks) + "; exec " +
                              std::string(PARTERRA_TILE_EXE) + " " + buildCommand({hgt}, dir / "store") + "\"");
    EXPECT_EQ(r.exitCode, 1) << "ulimit -f " << blocks << "\n" << r.output;
    EXPECT_NE(r.output.find("File too large"), std::string::npos) << "ulimit -f " << blocks << "\n" << r.output;
    EXPECT_NE(r.output.find("write failed"), std::string::npos) << "ulimit -f " << blocks << "\n" << r.output;
    expectOnly(dir, {});
  }
}

// Out of file descriptors (ulimit -n): wherever the tiler runs out (the
// input, its lock, the pack), it says so and leaves nothing behind; with
// enough it builds.
TEST(BadInput, BuildOutOfFileDescriptorsSaysSoAndLeavesNothing) {
  if (parterra::test::kUnderAddressSanitizer) {
    // Out of descriptors, the sanitizers' own runtime fails first (UBSan's
    // checks cannot read the process's maps): a finding about the limit, not the tiler.
    GTEST_SKIP() << "the sanitizers' runtime needs descriptors of its own";
  }
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  int refused = 0; // runs that started and ran out in the tiler
  for (int descriptors = 4; descriptors <= 12; ++descriptors) {
    const auto r = runCommand("sh -c \"ulimit -n " + std::to_string(descriptors) + "; exec " +
                              std::string(PARTERRA_TILE_EXE) + " " + buildCommand({hgt}, dir / "store") + "\"");
    const std::string what = "ulimit -n " + std::to_string(descriptors) + "\n" + r.output;
    if (r.exitCode == 127) { // the dynamic loader ran out first (how many the parent leaves open varies)
      continue;
    }
    if (r.exitCode == 0) {
      EXPECT_EQ(runTile("verify " + quote(dir / "store")).exitCode, 0) << what;
      std::filesystem::remove_all(dir / "store");
      continue;
    }
    ++refused;
    EXPECT_EQ(r.exitCode, 1) << what;
    EXPECT_NE(r.output.find("Too many open files"), std::string::npos) << what;
    expectOnly(dir, {});
  }
  EXPECT_GT(refused, 0) << "no limit fell inside the tiler";
}

// One build into a store at a time: a second build into a store another
// holds (its lock ".NAME.lock" beside it) is refused before it makes
// anything, naming the holder; with the holder gone, the build runs.
TEST(BadInput, ASecondBuildIntoAStoreInUseIsRefusedNamingTheHolder) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  {
    auto held = terrain::OutputLock::acquire(dir / ".store.lock", dir / "store");
    ASSERT_TRUE(held.ok()) << held.error();
    const auto r = runTile(buildCommand({hgt}, dir / "store") + " --force");
    expectFailure(r, {"store: in use by ", "(pid " + std::to_string(::getpid()) + ")"});
    expectOnly(dir, {".store.lock"});
  }
  expectOnly(dir, {});
  const auto ok = runTile(buildCommand({hgt}, dir / "store"));
  EXPECT_EQ(ok.exitCode, 0) << ok.output;
  expectOnly(dir, {"store"});
}

// Outputs never replace a file without --force, and never land in the store
// being read, --force or not (export --force STORE STORE/manifest.json, or
// relief into tiles.pack, destroyed the store).
TEST(BadInput, ReliefSynthAndExportGuardWhatTheyWouldReplace) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const std::string store = makeStore(dir, "store");
  const std::string png = dir / "relief.png", tif = dir / "synth.tif";
  std::ofstream(png) << "mine";
  std::ofstream(tif) << "mine";
  expectFailure(runTile("relief " + quote(store) + " " + quote(png)), {"relief.png: already exists", "--force"});
  expectFailure(runTile("synth --size 65 " + quote(tif)), {"synth.tif: already exists", "--force"});
  for (const auto& file : {png, tif}) {
    std::ifstream in(file);
    EXPECT_EQ(std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()), "mine") << file;
  }
  EXPECT_EQ(runTile("relief --force " + quote(store) + " " + quote(png)).exitCode, 0);
  EXPECT_EQ(runTile("synth --force --size 65 " + quote(tif)).exitCode, 0);
  for (const std::string& inside : {store + "/manifest.json", store + "/tiles.pack", store + "/../store/new.png"}) {
    expectFailure(runTile("relief --force " + quote(store) + " " + quote(inside)), {"inside the store"});
    expectFailure(runTile("export --force " + quote(store) + " " + quote(inside)), {"inside the store"});
  }
  EXPECT_TRUE(terrain::TileStore::open(store).ok());
  const auto verified = runTile("verify " + quote(store));
  EXPECT_EQ(verified.exitCode, 0) << verified.output;
  // The name says the format: a GeoTIFF under a .png name (or none) is refused, not written.
  for (const std::string name : {"heights.png", "heights.jpg", "heights"}) {
    expectFailure(runTile("synth --size 65 " + quote(dir / name)), {name + ": synth writes a GeoTIFF; name it .tif"});
    expectFailure(runTile("export " + quote(store) + " " + quote(dir / name)),
                  {name + ": export writes a GeoTIFF; name it .tif or .tiff"});
    EXPECT_FALSE(std::filesystem::exists(dir / name)) << name;
  }
  expectFailure(runTile("relief " + quote(store) + " " + quote(dir / "relief.jpg")),
                {"relief.jpg: relief writes a GeoTIFF or a PNG; name it .png or .tif or .tiff (not .jpg)"});
  EXPECT_FALSE(std::filesystem::exists(dir / "relief.jpg"));
  EXPECT_EQ(runTile("synth --size 65 " + quote(dir / "upper.TIFF")).exitCode, 0);
}

// Under ulimit -v the default --memory follows the limit (it was a fixed 1G,
// and eight threads' malloc arenas alone exhausted the address space: an
// uncaught std::bad_alloc, a core dump and a partial store left behind).
TEST(BadInput, UnderAnAddressSpaceLimitTheDefaultBudgetFollowsItAndNothingCrashes) {
  PARTERRA_SKIP_MEMORY_BUDGET_UNDER_ASAN(); // ASan's shadow cannot even map under ulimit -v
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  auto limited = [&](int kib, const std::string& args) {
    return runCommand("sh -c \"ulimit -v " + std::to_string(kib) + "; exec " + std::string(PARTERRA_TILE_EXE) + " " +
                      args + "\"");
  };
  const auto fits = limited(400000, buildCommand({hgt}, dir / "store") + " --threads 8");
  ASSERT_EQ(fits.exitCode, 0) << fits.output;
  EXPECT_NE(fits.output.find("--memory defaults to"), std::string::npos) << fits.output;
  EXPECT_NE(fits.output.find("ulimit -v allows 390 MiB"), std::string::npos) << fits.output;
  EXPECT_EQ(runTile("verify " + quote(dir / "store")).exitCode, 0);
  // Tighter: refused with the budget's reason, or out of memory, never a crash; nothing left behind.
  for (const int kib : {260000, 230000}) {
    const auto tight = limited(kib, buildCommand({hgt}, dir / "tight") + " --threads 8");
    if (tight.exitCode != 0) {
      EXPECT_EQ(tight.exitCode, 1) << tight.output;
      EXPECT_TRUE(tight.output.find("memory budget of") != std::string::npos ||
                  tight.output.find("out of memory") != std::string::npos)
          << tight.output;
    }
    std::error_code ec;
    std::filesystem::remove_all(dir / "tight", ec);
    expectOnly(dir, {"store"});
  }
  // A budget above the limit is said to be so.
  const auto over = limited(400000, buildCommand({hgt}, dir / "over") + " --memory 4G");
  EXPECT_NE(over.output.find("--memory 4G is more than"), std::string::npos) << over.output;
}

namespace {

// A copy of `raster` as `bands` bands of band 1's values, coloured as `colours` (one per band).
bool writeBands(const std::string& path, const Raster& r, const std::vector<GDALColorInterp>& colours,
                bool colourTable = false) {
  GDALAllRegister();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  const int bands = static_cast<int>(colours.size());
  std::unique_ptr<GDALDataset> ds(driver->Create(path.c_str(), r.width, r.height, bands, GDT_Byte, nullptr));
  if (!ds) {
    return false;
  }
  auto gt = r.geoTransform;
  ds->SetGeoTransform(gt.data());
  OGRSpatialReference srs;
  srs.importFromEPSG(32610);
  ds->SetSpatialRef(&srs);
  auto values = r.values;
  for (int b = 1; b <= bands; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b);
    band->SetColorInterpretation(colours[std::size_t(b - 1)]);
    if (colourTable) {
      GDALColorTable table;
      const GDALColorEntry grey{128, 128, 128, 255};
      table.SetColorEntry(0, &grey);
      band->SetColorTable(&table);
    }
    if (band->RasterIO(GF_Write, 0, 0, r.width, r.height, values.data(), r.width, r.height, GDT_Float64, 0, 0,
                       nullptr) != CE_None) {
      return false;
    }
  }
  return true;
}

} // namespace

// Inputs whose meaning is doubtful are tiled, with a warning that names the
// input and what looks wrong: an image's bands, a palette, pixels finer than
// any DEM (degree-sized values under a metric CRS, 1e-12-degree pixels). A
// plain DEM gets no warning.
TEST(BadInput, DoubtfulInputsAreTiledWithAWarningNamingWhatLooksWrong) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  const Raster base = ramp(64);
  ASSERT_TRUE(writeBands(dir / "rgb.tif", base, {GCI_RedBand, GCI_GreenBand, GCI_BlueBand}));
  ASSERT_TRUE(writeBands(dir / "two.tif", base, {GCI_GrayIndex, GCI_Undefined}));
  ASSERT_TRUE(writeBands(dir / "palette.tif", base, {GCI_PaletteIndex}, true));
  Raster degrees = base;
  degrees.geoTransform = {-124.0, 1.0 / 1200, 0, 50.0, 0, -1.0 / 1200};
  ASSERT_TRUE(writeRaster(dir / "degrees-in-utm.tif", degrees, GDT_Float32, 32610));
  Raster tiny = base;
  tiny.geoTransform = {-124.0, 1e-12, 0, 50.0, 0, -1e-12};
  ASSERT_TRUE(writeRaster(dir / "tiny.tif", tiny, GDT_Float32, 4326));
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"rgb.tif", {"3 bands", "Red", "band 1 alone", "image, not a DEM"}},
      {"two.tif", {"2 bands", "band 1 alone"}},
      {"palette.tif", {"colour table", "paletted image"}},
      {"degrees-in-utm.tif", {"projected CRS", "0.000833", "finer than any DEM", "check its CRS"}},
      {"tiny.tif", {"1e-12", "degrees", "finer than any DEM"}},
  };
  for (const auto& [name, mentions] : cases) {
    const auto r = runTile(buildCommand({dir / name}, dir / (name + ".store")));
    EXPECT_EQ(r.exitCode, 0) << name << ": " << r.output;
    EXPECT_NE(r.output.find("warning: " + (dir / name) + ": "), std::string::npos) << name << r.output;
    for (const auto& m : mentions) {
      EXPECT_NE(r.output.find(m), std::string::npos) << name << ": expected '" << m << "' in: " << r.output;
    }
  }
  const auto plain = runTile(buildCommand({hgt}, dir / "plain.store"));
  EXPECT_EQ(plain.exitCode, 0) << plain.output;
  EXPECT_EQ(plain.output.find("warning"), std::string::npos) << plain.output;
}

// The same file twice in a mosaic, by the same name, another spelling of its
// path or a link to it, is refused before anything is made.
TEST(BadInput, TheSameFileTwiceInAMosaicIsRefused) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(east, "srtm/N49W123.tif");
  ScratchDir dir;
  std::filesystem::create_symlink(west, dir / "link.tif");
  const std::string spelled = (std::filesystem::path(west).parent_path() / "." / "N49W124.tif").string();
  for (const std::string& again : {west, spelled, dir / "link.tif"}) {
    const auto r = runTile(buildCommand({west, east, again}, dir / "out"));
    expectFailure(r, {again + ": the same file as " + west, "given twice"});
    expectOnly(dir, {"link.tif"});
  }
}

namespace {

// Edits a store's manifest as JSON.
void editManifest(const std::string& store, const std::function<void(nlohmann::json&)>& edit) {
  std::ifstream in(store + "/manifest.json");
  nlohmann::json j = nlohmann::json::parse(in);
  edit(j);
  std::ofstream(store + "/manifest.json") << j.dump(2);
}

// Edits index entry `entry` (its bytes at `offset`, kIndexEntryBytes each) and
// writes the index's checksum again, as a careless tool would.
void editEntry(const std::string& store, std::size_t entry, std::size_t offset, const void* value, std::size_t bytes) {
  std::ifstream in(store + "/tiles.idx", std::ios::binary);
  std::vector<std::uint8_t> idx((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::memcpy(idx.data() + terrain::kIndexHeaderBytes + entry * terrain::kIndexEntryBytes + offset, value, bytes);
  const std::uint32_t crc =
      terrain::crc32(idx.data() + terrain::kIndexHeaderBytes, idx.size() - terrain::kIndexHeaderBytes);
  std::memcpy(idx.data() + 20, &crc, 4);
  std::ofstream(store + "/tiles.idx", std::ios::binary)
      .write(reinterpret_cast<const char*>(idx.data()), static_cast<std::streamsize>(idx.size()));
}

} // namespace

// What readers trust is checked: by verify where only a whole read can tell
// (bytes after the last tile, the manifest's codec, filled voids and CRS
// against the tiles), by every reader where the index or manifest alone tells
// (NaN bounds, voids over the samples, the frame without its CRS, bounds
// that disagree with the geotransform). Export refuses a CRS GDAL cannot read
// rather than writing a GeoTIFF without one.
TEST(BadInput, VerifyAndTheReadersCheckWhatTheReadersTrust) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N49W124.tif");
  ScratchDir dir;
  const std::string pristine = dir / "pristine";
  ASSERT_EQ(runTile(buildCommand({hgt}, pristine)).exitCode, 0);
  ASSERT_EQ(runTile("verify " + quote(pristine)).exitCode, 0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::uint32_t manyVoids = 1000000;
  struct Case {
    std::string name;
    std::function<void(const std::string&)> damage;
    bool atOpen; // refused by every reader (info), not by verify alone
    std::vector<std::string> mentions;
  };
  const std::vector<Case> cases = {
      {"appended",
       [](const std::string& s) { std::ofstream(s + "/tiles.pack", std::ios::app | std::ios::binary) << "trailer"; },
       false,
       {"tiles.pack holds 7 bytes after the last tile's payload"}},
      {"gap",
       [](const std::string& s) {
         // The root's payload moved 5 bytes on: a hole before it.
         auto opened = terrain::TileStore::open(s);
         const auto& entries = opened->entries();
         const auto root = static_cast<std::size_t>(
             std::find_if(entries.begin(), entries.end(), [](const auto& e) { return e.key.level == 0; }) -
             entries.begin());
         const std::uint64_t offset = entries[root].offset + 5;
         editEntry(s, root, 12, &offset, 8);
       },
       false,
       {"belong to no tile"}},
      {"codec",
       [](const std::string& s) { editManifest(s, [](auto& j) { j["codec"] = "lz4"; }); },
       false,
       {"codec is lz4 but", "zstd"}},
      {"filled",
       [](const std::string& s) { editManifest(s, [](auto& j) { j["filled_voids"] = std::uint64_t{1000000000000}; }); },
       false,
       {"filled_voids is 1000000000000"}},
      {"frame",
       [](const std::string& s) { editManifest(s, [](auto& j) { j["frame"] = "projected"; }); },
       false,
       {"frame is projected but crs_wkt is a geographic CRS"}},
      {"crs",
       [](const std::string& s) { editManifest(s, [](auto& j) { j["crs_wkt"] = "GEOGCS[\"broken"; }); },
       false,
       {"crs_wkt is not a CRS GDAL can read"}},
      {"nan-bounds",
       [&](const std::string& s) {
         editEntry(s, 3, 28, &nan, 4);
         editEntry(s, 3, 32, &nan, 4);
       },
       true,
       {"tiles.idx: entry 3", "heights nan .. nan m"}},
      {"nan-error", [&](const std::string& s) { editEntry(s, 3, 36, &nan, 4); }, true, {"entry 3", "error nan"}},
      {"voids",
       [&](const std::string& s) { editEntry(s, 5, 40, &manyVoids, 4); },
       true,
       {"entry 5", "1000000 filled voids, more than the tile's 4225 samples"}},
      {"unreferenced",
       [](const std::string& s) {
         editManifest(s, [](auto& j) {
           j["frame"] = "unreferenced";
           j["spacing"] = 30.0;
         });
       },
       true,
       {"frame is unreferenced with a crs_wkt"}},
      {"inverted-bounds",
       [](const std::string& s) {
         editManifest(s, [](auto& j) {
           auto b = j["source_bounds"];
           j["source_bounds"] = {b[2], b[3], b[0], b[1]};
         });
       },
       true,
       {"source_bounds", "disagree with the geotransform's -124, 49, -123, 50"}},
  };
  for (const Case& c : cases) {
    const std::string store = dir / c.name;
    std::filesystem::copy(pristine, store);
    c.damage(store);
    const auto info = runTile("info " + quote(store));
    const auto verify = runTile("verify " + quote(store));
    if (c.atOpen) {
      expectFailure(info, c.mentions);
    } else {
      EXPECT_EQ(info.exitCode, 0) << c.name << ": " << info.output;
    }
    expectFailure(verify, c.mentions);
    EXPECT_NE(verify.output.find(store), std::string::npos) << c.name << ": " << verify.output;
  }
  expectFailure(runTile("export " + quote(dir / "crs") + " " + quote(dir / "crs.tif")),
                {"crs_wkt is not a CRS GDAL can read", "cannot export"});
  EXPECT_FALSE(std::filesystem::exists(dir / "crs.tif"));
}

// A GeoTIFF cut short loses its georeference tags before its samples: it is
// told it is truncated or damaged (GDAL's words with it), not to give
// --spacing, alone or in a mosaic. A valid .hgt under another name is told
// that GDAL's SRTM driver needs the NxxEyyy name.
TEST(BadInput, CutShortGeoTiffsAndRenamedHgtFilesAreToldWhatHappened) {
  PARTERRA_REQUIRE_DATA(tif, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N27E086.hgt");
  ScratchDir dir;
  copyPrefix(tif, dir / "cut300.tif", 300);
  copyPrefix(tif, dir / "cut3000.tif", 3000);
  const auto cut300 = runTile(buildCommand({dir / "cut300.tif"}, dir / "out"));
  expectFailure(cut300, {"cut300.tif: has no georeference; it is truncated or damaged: its last row (1200) cannot be "
                         "read (GDAL: "});
  EXPECT_EQ(cut300.output.find("give --spacing"), std::string::npos) << cut300.output;
  expectFailure(runTile(buildCommand({dir / "cut3000.tif"}, dir / "out")),
                {"cut3000.tif: has no georeference; it may be truncated or damaged (GDAL: ", "IO error"});
  expectFailure(runTile(buildCommand({tif, dir / "cut300.tif"}, dir / "out")),
                {"mosaic inputs must be georeferenced", "cut300.tif is not; it is truncated or damaged"});
  std::filesystem::copy_file(hgt, dir / "everest.hgt");
  std::filesystem::copy_file(hgt, dir / "dem.bin");
  for (const std::string name : {"everest.hgt", "dem.bin"}) {
    expectFailure(runTile(buildCommand({dir / name}, dir / "out")),
                  {name + ": not a raster GDAL can read", "SRTM 3-arc-second tile's", "NxxEyyy.hgt"});
  }
  expectOnly(dir, {"cut300.tif", "cut3000.tif", "dem.bin", "everest.hgt"});
}

namespace {

// Copies `from` into GDAL's virtual file `to` (a member of a new zip, a gzip file, /vsimem/).
bool copyIntoVsi(const std::string& from, const std::string& to) {
  std::ifstream in(from, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  VSILFILE* f = VSIFOpenL(to.c_str(), "wb");
  if (f == nullptr) {
    return false;
  }
  const bool written = VSIFWriteL(bytes.data(), 1, bytes.size(), f) == bytes.size();
  return VSIFCloseL(f) == 0 && written;
}

std::vector<std::uint8_t> fileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

} // namespace

// Any path GDAL opens is taken, as GDAL's tools take it: a member of a zip or
// tar, a gzip file, a /vsimem/ file (in process), and a mosaic of them; the
// store holds the same tiles as one built from the plain file, and records
// the archive's absolute path. A member that is not there, or a URL that
// cannot be reached, is GDAL's error, named.
TEST(BadInput, GdalVirtualFileSystemPathsAreTiledAsGdalOpensThem) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(east, "srtm/N49W123.tif");
  ScratchDir dir;
  GDALAllRegister();
  ASSERT_TRUE(copyIntoVsi(hgt, "/vsizip/" + (dir / "n57.zip") + "/N57E011.hgt"));
  ASSERT_TRUE(copyIntoVsi(west, "/vsigzip/" + (dir / "west.tif.gz")));
  ASSERT_EQ(runCommand("tar -C " + quote(std::filesystem::path(east).parent_path().string()) + " -cf " +
                       quote(dir / "east.tar") + " N49W123.tif")
                .exitCode,
            0);
  ASSERT_EQ(runTile(buildCommand({hgt}, dir / "plain")).exitCode, 0);
  const auto zipped = runTile(buildCommand({"/vsizip/" + (dir / "n57.zip") + "/N57E011.hgt"}, dir / "zipped"));
  ASSERT_EQ(zipped.exitCode, 0) << zipped.output;
  EXPECT_EQ(fileBytes(dir / "zipped/tiles.pack"), fileBytes(dir / "plain/tiles.pack"));
  // Relative to the working folder, the archive is recorded by its absolute path.
  const auto relative = runCommand("cd " + quote(dir / "") + " && " + std::string(PARTERRA_TILE_EXE) +
                                   " build -q /vsizip/n57.zip/N57E011.hgt -o relative");
  ASSERT_EQ(relative.exitCode, 0) << relative.output;
  auto store = terrain::TileStore::open(dir / "relative");
  ASSERT_TRUE(store.ok()) << store.error();
  EXPECT_EQ(store->manifest().sources.at(0).path, "/vsizip/" + (dir / "n57.zip") + "/N57E011.hgt");
  const auto mosaic = runTile(buildCommand(
      {"/vsigzip/" + (dir / "west.tif.gz"), "/vsitar/" + (dir / "east.tar") + "/N49W123.tif"}, dir / "mosaic"));
  ASSERT_EQ(mosaic.exitCode, 0) << mosaic.output;
  EXPECT_NE(mosaic.output.find("2401x1201 samples"), std::string::npos) << mosaic.output;
  // In process: a /vsimem/ raster.
  ASSERT_TRUE(copyIntoVsi(hgt, "/vsimem/parterra-test/N57E011.hgt"));
  auto inMemory = datatools::DemSource::open({"/vsimem/parterra-test/N57E011.hgt"}, {});
  ASSERT_TRUE(inMemory.ok()) << inMemory.error();
  EXPECT_EQ(inMemory->width(), 1201);
  VSIUnlink("/vsimem/parterra-test/N57E011.hgt");
  expectFailure(runTile(buildCommand({"/vsizip/" + (dir / "n57.zip") + "/missing.hgt"}, dir / "out")),
                {"missing.hgt: GDAL finds no such file (in its virtual file system /vsizip/)"});
  expectFailure(runTile(buildCommand({"/vsicurl/http://127.0.0.1:9/dem.tif"}, dir / "out")),
                {"/vsicurl/http://127.0.0.1:9/dem.tif: GDAL finds no such file", "(GDAL: "});
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

// A mosaic with a gap is tiled as gdalbuildvrt makes it: the gap is no-data,
// filled from its neighbours (one block) with a warning naming the gap, or
// refused by the void filler where the blocks cannot reach across it;
// --refuse-gaps keeps the refusal, and inputs too far apart (mostly gap)
// are refused.
TEST(BadInput, AMosaicWithAGapHasNoDataThereUnlessGapsAreRefused) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(east, "srtm/N49W123.tif");
  ScratchDir dir;
  const Raster full = readRaster(east);
  Raster half = full;
  half.height = 600; // the northern half: the south-east quarter of the mosaic is in no input
  half.values.resize(std::size_t(half.width) * half.height);
  ASSERT_TRUE(writeRaster(dir / "ne-half.tif", half, GDT_Int16, 4326));
  const auto gap = runTile(buildCommand({west, dir / "ne-half.tif"}, dir / "gap"));
  ASSERT_EQ(gap.exitCode, 0) << gap.output;
  EXPECT_NE(gap.output.find("warning: " + west + ", " + (dir / "ne-half.tif") +
                            ": the inputs leave a gap: mosaic samples 1201..2400 x 600..1200 (25.0 % of the "
                            "2401x1201 mosaic) in no input: no-data there"),
            std::string::npos)
      << gap.output;
  auto store = terrain::TileStore::open(dir / "gap");
  ASSERT_TRUE(store.ok()) << store.error();
  EXPECT_GE(store->manifest().filledVoids, 1200u * 601u) << "every gap sample is a filled void";
  EXPECT_EQ(runTile("verify " + quote(dir / "gap")).exitCode, 0);
  const auto refused = runTile(buildCommand({west, dir / "ne-half.tif"}, dir / "refused") + " --refuse-gaps");
  expectFailure(refused, {"mosaic samples 1201..2400 x 600..1200", "--refuse-gaps"});
  if (!kUnderAddressSanitizer) { // ASan's shadow is resident memory too: 100M is no budget there
    const auto blocks = runTile(buildCommand({west, dir / "ne-half.tif"}, dir / "blocks") + " --memory 100M");
    expectFailure(blocks, {"more than --void-radius 256 samples from any valid one"});
  }
  expectOnly(dir, {"gap", "ne-half.tif"});
}

// The exit codes the README documents: 0 done (and --help, --version), 1 an error, 2 a
// command line that cannot be read, whatever CLI11 calls it (it returned
// 105-109).
TEST(BadInput, ExitCodesAreTheDocumentedOnes) {
  const std::string view = PARTERRA_VIEW_EXE;
  EXPECT_EQ(runTile("--help").exitCode, 0);
  EXPECT_EQ(runTile("build --help").exitCode, 0);
  EXPECT_EQ(runTile("verify /nonexistent-store").exitCode, 1);
  for (const std::string& line : {std::string("--bogus"), std::string("nosuch"), std::string("build"),
                                  std::string("build x.tif -o y --tile-size 3"), std::string("info")}) {
    EXPECT_EQ(runTile(line).exitCode, 2) << line;
  }
  // --version: the version, the commit and the store format, exit 0.
  const auto version = runTile("--version");
  EXPECT_EQ(version.exitCode, 0);
  EXPECT_EQ(version.output.rfind("parterra-tile 0.", 0), 0u) << version.output;
  EXPECT_NE(version.output.find("(commit "), std::string::npos) << version.output;
  EXPECT_NE(version.output.find("store format " + std::to_string(terrain::kFormatVersion)), std::string::npos);
  const auto viewVersion = runCommand(view + " --version");
  EXPECT_EQ(viewVersion.exitCode, 0);
  EXPECT_EQ(viewVersion.output.rfind("parterra-view 0.", 0), 0u) << viewVersion.output;
  EXPECT_EQ(runCommand(view + " --help").exitCode, 0);
  EXPECT_EQ(runCommand(view + " --bogus").exitCode, 2);
  EXPECT_EQ(runCommand(view).exitCode, 2) << "the store is required";
}
