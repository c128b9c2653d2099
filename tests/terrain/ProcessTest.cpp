#include <terrain/Process.h>

#include <cmath>

#include "TestSupport.h"

#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

using terrain::parseBytes;
using terrain::parseByteSize;

TEST(ByteSizeTest, AcceptsTheUsualSpellings) {
  EXPECT_EQ(parseBytes("512M"), 512ull << 20);
  EXPECT_EQ(parseBytes("512m"), 512ull << 20);
  EXPECT_EQ(parseBytes("512MB"), 512ull << 20);
  EXPECT_EQ(parseBytes("512MiB"), 512ull << 20);
  EXPECT_EQ(parseBytes("2GB"), 2ull << 30);
  EXPECT_EQ(parseBytes("1.5G"), 3ull << 29);
  EXPECT_EQ(parseBytes("64 K"), 64ull << 10);
  EXPECT_EQ(parseBytes("1T"), 1ull << 40);
  EXPECT_EQ(parseBytes("1048576"), 1048576u);
}

TEST(ByteSizeTest, RefusesOverflowAndOddNumbers) {
  for (const char* bad : {"99999999999999G", "18446744073709551616", "inf", "nan", "0x100M", "1e3M", "-1", " 5M", "",
                          "M", "0.5", "1.5", "5Q", "5 MBs"}) {
    EXPECT_FALSE(parseBytes(bad).has_value()) << bad;
  }
  EXPECT_EQ(parseBytes("18446744073709551615"), 18446744073709551615ull);
  std::uint64_t v = 7;
  EXPECT_FALSE(parseByteSize("0", v)); // a budget of nothing
  EXPECT_EQ(v, 7u);
  EXPECT_TRUE(parseByteSize("1G", v));
  EXPECT_EQ(v, 1ull << 30);
}

// A full disk, as a file-size limit makes it (in a child, so the limit and
// the ignored SIGXFSZ stay there): the write fails naming the file, and what
// was there before is untouched, with no temporary left beside it.
TEST(ListOptions, EveryItemIsKeptAndAnEmptyOneIsAnError) {
  using Items = std::vector<std::string_view>;
  EXPECT_EQ(terrain::splitList("0.5,1,2"), (Items{"0.5", "1", "2"}));
  EXPECT_EQ(terrain::splitList("1:2"), (Items{"1:2"}));
  for (const char* bad : {"", ",", "1,", ",1", "1,,2", ",,"}) {
    EXPECT_FALSE(terrain::splitList(bad).has_value()) << "'" << bad << "'";
  }
  EXPECT_EQ(terrain::parseNumber("-123.25"), -123.25);
  EXPECT_EQ(terrain::parseNumber("1e3"), 1000.0);
  EXPECT_TRUE(std::isinf(terrain::parseNumber("inf").value_or(0)));
  for (const char* bad : {"", " 1", "1 ", "1x", "x", "1,2", "--1"}) {
    EXPECT_FALSE(terrain::parseNumber(bad).has_value()) << "'" << bad << "'";
  }
}

TEST(WriteFileAtomically, ReportsAFullDiskAndKeepsWhatWasThere) {
  const auto dir = std::filesystem::temp_directory_path() / ("parterra-full-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "out.bin").string();
  ASSERT_TRUE(terrain::writeFileAtomically(path, "before").ok());
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    const auto r = terrain::writeFileAtomically(path, std::string(1 << 20, 'x'));
    const bool named = !r.ok() && r.error().find(path + ": write failed") != std::string::npos;
    ::_exit(named ? 0 : 1);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "before");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator{}), 1);
  std::filesystem::remove_all(dir);
}

TEST(IsWithin, ComparesWholePathComponentsAfterResolvingDots) {
  const auto dir = std::filesystem::temp_directory_path() / ("parterra-within-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "store");
  const std::string store = (dir / "store").string();
  EXPECT_TRUE(terrain::isWithin(store, store));
  EXPECT_TRUE(terrain::isWithin(store + "/manifest.json", store));
  EXPECT_TRUE(terrain::isWithin(store + "/../store/x/y.png", store + "/"));
  EXPECT_FALSE(terrain::isWithin(store + "2/manifest.json", store)); // a sibling sharing the prefix
  EXPECT_FALSE(terrain::isWithin(store + "/../out.png", store));
  std::filesystem::remove_all(dir);
}

TEST(ProcessTest, AFreedFrameBufferIsReusedWithoutFaultingItsPagesInAgain) {
  if (parterra::test::kSanitizerAllocator) {
    GTEST_SKIP() << "a sanitizer's malloc: glibc's options do not apply";
  }
  ASSERT_TRUE(terrain::keepFreedMemoryForReuse());
  // A 1280x1024 frame's buffers as a frame allocates and frees them: its
  // colour and depth, coded parts, a read-back freed before the next.
  constexpr std::size_t kBytes = std::size_t(1280) * 1024 * 8;
  const auto frame = [] {
    std::vector<unsigned char> readBack(kBytes / 2, 1);
    const std::vector<unsigned char> coded(kBytes / 4, 2);
    const std::vector<unsigned char> image(kBytes, 3);
    readBack = {};
    const std::vector<unsigned char> decoded(kBytes / 2 + 4096, 4);
    volatile unsigned char sink = static_cast<unsigned char>(image[7] ^ decoded[9] ^ coded[5]);
    (void)sink;
  };
  frame();
  const auto minorFaults = [] {
    rusage usage{};
    ::getrusage(RUSAGE_SELF, &usage);
    return usage.ru_minflt;
  };
  const long before = minorFaults();
  for (int i = 0; i < 8; ++i) {
    frame();
  }
  // Without the options glibc gives some back and faults them in again:
  // 45832 faults over the 8 frames, measured with this pattern in a program
  // that did not call it.
  EXPECT_LT(minorFaults() - before, 8 * long(kBytes / 4096) / 16);
}

// An output lock: a second holder of the same path is refused, naming the
// first (this program and its pid); the lock file goes with its holder, and
// a moved lock still holds (a Result carries it out of acquire).
TEST(OutputLock, ASecondHolderIsRefusedNamingTheFirstAndTheFileGoesWithIt) {
  const auto dir = std::filesystem::temp_directory_path() / ("parterra-lock-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string path = (dir / ".out.lock").string();
  {
    auto first = terrain::OutputLock::acquire(path, "out");
    ASSERT_TRUE(first.ok()) << first.error();
    terrain::OutputLock moved = std::move(*first);
    const auto second = terrain::OutputLock::acquire(path, "out");
    ASSERT_FALSE(second.ok());
    EXPECT_NE(second.error().find("out: in use by "), std::string::npos) << second.error();
    EXPECT_NE(second.error().find("(pid " + std::to_string(::getpid()) + ")"), std::string::npos) << second.error();
    EXPECT_NE(second.error().find(path), std::string::npos) << second.error();
    EXPECT_TRUE(std::filesystem::exists(path));
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  auto again = terrain::OutputLock::acquire(path, "out");
  EXPECT_TRUE(again.ok()) << again.error();
  // A lock in a folder that is not there says what it could not make.
  const auto nowhere = terrain::OutputLock::acquire((dir / "no-such" / ".lock").string(), "no-such");
  ASSERT_FALSE(nowhere.ok());
  EXPECT_NE(nowhere.error().find("cannot create its lock file"), std::string::npos) << nowhere.error();
  std::filesystem::remove_all(dir);
}
