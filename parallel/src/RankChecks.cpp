#include <parallel/RankChecks.h>

#include <cstdio>

namespace parallel {

std::vector<std::string> gatherText(Communicator* comm, const std::string& mine) {
  if (comm == nullptr) {
    return {mine};
  }
  const auto* text = reinterpret_cast<const std::byte*>(mine.data());
  std::vector<std::byte> bytes(text, text + mine.size()); // not memcpy: an empty vector has no data() to copy to
  std::vector<std::string> all;
  for (const auto& b : comm->gather(std::move(bytes), 0)) {
    all.emplace_back(reinterpret_cast<const char*>(b.data()), b.size());
  }
  return all;
}

bool everyRankOk(Communicator* comm, const std::string& error, std::string_view tool) {
  const std::string name(tool);
  if (comm == nullptr) {
    if (!error.empty()) {
      std::fprintf(stderr, "%s: error: %s\n", name.c_str(), error.c_str());
    }
    return error.empty();
  }
  const auto all = gatherText(comm, error);
  const bool ok = comm->allOk(error.empty());
  for (std::size_t k = 0; k < all.size(); ++k) {
    if (!all[k].empty()) {
      std::fprintf(stderr, "%s: error: rank %zu: %s\n", name.c_str(), k, all[k].c_str());
    }
  }
  return ok;
}

} // namespace parallel
