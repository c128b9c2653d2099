#include <parallel/RankChecks.h>

#include <algorithm>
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
  // An error every rank met alike (the same flags, the same file) is said once.
  const bool alike = !all.empty() && !all.front().empty() &&
                     std::all_of(all.begin(), all.end(), [&](const std::string& e) { return e == all.front(); });
  if (alike && all.size() > 1) {
    std::fprintf(stderr, "%s: error: %s (every rank)\n", name.c_str(), all.front().c_str());
    return ok;
  }
  for (std::size_t k = 0; k < all.size(); ++k) {
    if (!all[k].empty()) {
      std::fprintf(stderr, "%s: error: rank %zu: %s\n", name.c_str(), k, all[k].c_str());
    }
  }
  return ok;
}

terrain::Result<void> ranksAgree(Communicator* comm, std::string_view what, const std::string& mine) {
  if (comm == nullptr) {
    return {};
  }
  const auto all = gatherText(comm, mine);
  std::string disagreement;
  for (std::size_t k = 1; k < all.size() && disagreement.empty(); ++k) {
    if (all[k] == all[0]) {
      continue;
    }
    // The first line that differs: a key of a configuration, a field of an identity.
    std::size_t at = 0;
    while (at < all[k].size() && at < all[0].size() && all[k][at] == all[0][at]) {
      ++at;
    }
    auto lineAt = [&](const std::string& text) {
      const std::size_t begin = text.rfind('\n', at == 0 ? 0 : at - 1);
      const std::size_t from = begin == std::string::npos || at == 0 ? 0 : begin + 1;
      const std::size_t end = text.find('\n', from);
      return text.substr(from, end == std::string::npos ? std::string::npos : end - from);
    };
    disagreement = "the ranks disagree: rank " + std::to_string(k) + "'s " + std::string(what) + " has '" +
                   lineAt(all[k]) + "' where rank 0's has '" + lineAt(all[0]) + "'";
  }
  // Every rank learns rank 0's verdict, so every rank ends alike.
  std::vector<std::byte> bytes(disagreement.size());
  std::transform(disagreement.begin(), disagreement.end(), bytes.begin(), [](char c) { return std::byte(c); });
  comm->broadcast(bytes, 0);
  if (bytes.empty()) {
    return {};
  }
  return terrain::fail(std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

} // namespace parallel
