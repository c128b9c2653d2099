#include <terrain/TileCodec.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <tuple>

using terrain::Codec;
using terrain::SampleType;

namespace {

std::vector<float> terrainLike(int n, SampleType type) {
  std::vector<float> v(std::size_t(n) * n);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> noise(-3, 3);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double h = 1500 + 900 * std::sin(i * 0.05) * std::cos(j * 0.03) + noise(rng);
      v[std::size_t(j) * n + i] = type == SampleType::Float32 ? static_cast<float>(h * 1.37)
                                  : type == SampleType::Int16 ? static_cast<float>(std::round(h - 2000))
                                                              : static_cast<float>(std::round(h * 20));
    }
  }
  v[0] = type == SampleType::Int16 ? -32767.0f : v[0]; // extremes survive the delta filter
  v[1] = type == SampleType::UInt16 ? 65535.0f : v[1];
  return v;
}

class TileCodecRoundTrip : public ::testing::TestWithParam<std::tuple<SampleType, Codec>> {};

} // namespace

TEST_P(TileCodecRoundTrip, DecodesExactlyWhatWasEncoded) {
  const auto [type, codec] = GetParam();
  const int n = 257;
  const auto raw = terrainLike(n, type);
  const auto encoded = terrain::encodeTile(raw.data(), n, n, type, codec);
  ASSERT_TRUE(encoded.ok()) << encoded.error();
  const auto& enc = *encoded;
  auto dec = terrain::decodeTile(enc.bytes.data(), enc.bytes.size(), n, n, type, codec, enc.checksum, "t");
  ASSERT_TRUE(dec.ok()) << dec.error();
  EXPECT_EQ(*dec, raw);
  if (codec != Codec::None) {
    EXPECT_LT(enc.bytes.size(), raw.size() * terrain::sampleBytes(type)) << "terrain should compress";
  }
}

TEST_P(TileCodecRoundTrip, ReportsADamagedPayloadInsteadOfDecodingGarbage) {
  const auto [type, codec] = GetParam();
  const int n = 65;
  const auto raw = terrainLike(n, type);
  auto encoded = terrain::encodeTile(raw.data(), n, n, type, codec);
  ASSERT_TRUE(encoded.ok()) << encoded.error();
  auto enc = *encoded;
  enc.bytes[enc.bytes.size() / 2] ^= 0x5a;
  auto dec =
      terrain::decodeTile(enc.bytes.data(), enc.bytes.size(), n, n, type, codec, enc.checksum, "store s, tile 1/2/3");
  ASSERT_FALSE(dec.ok());
  EXPECT_NE(dec.error().find("store s, tile 1/2/3"), std::string::npos) << dec.error();
  // Truncated payloads too.
  auto cut = terrain::decodeTile(enc.bytes.data(), enc.bytes.size() / 3, n, n, type, codec, enc.checksum, "t");
  EXPECT_FALSE(cut.ok());
}

INSTANTIATE_TEST_SUITE_P(AllTypesAndCodecs, TileCodecRoundTrip,
                         ::testing::Combine(::testing::Values(SampleType::Int16, SampleType::UInt16,
                                                              SampleType::Float32),
                                            ::testing::Values(Codec::None, Codec::Lz4, Codec::Zstd)),
                         [](const auto& param) {
                           return terrain::toString(std::get<0>(param.param)) + "_" +
                                  terrain::toString(std::get<1>(param.param));
                         });
