#pragma once
// What the codec suites share: every codec as a test parameter, and its test
// name.

#include <parallel/Codec.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

namespace parterra::test {

// Every codec, in wire order.
inline std::vector<parallel::CodecId> allCodecs() {
  std::vector<parallel::CodecId> ids;
  ids.reserve(parallel::codecCount);
  for (int i = 0; i < parallel::codecCount; ++i) {
    ids.push_back(parallel::CodecId(i));
  }
  return ids;
}

// The codec's name as a test name: rle-component -> rle_component.
inline std::string codecTestName(const ::testing::TestParamInfo<parallel::CodecId>& info) {
  std::string name(parallel::codecFor(info.param).name());
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

} // namespace parterra::test
