#include <parallel/RankGroup.h>

#include <algorithm>
#include <cstdlib>
#include <string>

namespace parallel {

namespace {

constexpr int tagBroadcast = tags::rankGroupBegin;       // 400
constexpr int tagGather = tags::rankGroupBegin + 1;      // 401
constexpr int tagAllOk = tags::rankGroupBegin + 2;       // 402
constexpr int tagAllOkResult = tags::rankGroupBegin + 3; // 403

} // namespace

RankGroup::RankGroup(Communicator& parent, std::vector<int> members) : parent_(parent), members_(std::move(members)) {
  std::vector<int> sorted = members_;
  std::sort(sorted.begin(), sorted.end());
  const bool distinct = std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end();
  const bool inside = !sorted.empty() && sorted.front() >= 0 && sorted.back() < parent.size();
  const auto me = std::find(members_.begin(), members_.end(), parent.rank());
  if (!distinct || !inside || me == members_.end()) {
    throw CommunicatorError("rank group: rank " + std::to_string(parent.rank()) + " made a group of " +
                            std::to_string(members_.size()) +
                            " ranks that are not distinct ranks of the parent including itself");
  }
  rank_ = int(me - members_.begin());
}

void RankGroup::post(int to, int tag, std::vector<std::byte> data) {
  parent_.post(parentRank(to), tag, std::move(data));
}

std::vector<std::byte> RankGroup::receive(int from, int tag) { return parent_.receive(parentRank(from), tag); }

void RankGroup::broadcast(std::vector<std::byte>& data, int root) {
  if (rank_ == root) {
    for (int r = 0; r < size(); ++r) {
      if (r != root) {
        post(r, tagBroadcast, data);
      }
    }
    flush();
  } else {
    data = receive(root, tagBroadcast);
  }
}

std::vector<std::vector<std::byte>> RankGroup::gather(std::vector<std::byte> mine, int root) {
  if (rank_ != root) {
    post(root, tagGather, std::move(mine));
    flush();
    return {};
  }
  std::vector<std::vector<std::byte>> all(members_.size());
  for (int r = 0; r < size(); ++r) {
    if (r != root) {
      all[std::size_t(r)] = receive(r, tagGather);
    }
  }
  all[std::size_t(root)] = std::move(mine);
  return all;
}

bool RankGroup::allOk(bool mine) {
  const std::vector<std::byte> flag{std::byte(mine ? 1 : 0)};
  bool all = mine;
  if (rank_ != 0) {
    post(0, tagAllOk, flag);
    flush();
    const std::vector<std::byte> result = receive(0, tagAllOkResult);
    return result.size() == 1 && result.front() == std::byte(1);
  }
  for (int r = 1; r < size(); ++r) {
    const std::vector<std::byte> got = receive(r, tagAllOk);
    all = all && got.size() == 1 && got.front() == std::byte(1);
  }
  for (int r = 1; r < size(); ++r) {
    post(r, tagAllOkResult, {std::byte(all ? 1 : 0)});
  }
  flush();
  return all;
}

void RankGroup::abort(int code) {
  parent_.abort(code);
  std::abort(); // not reached: the parent's abort does not return
}

void RankGroup::globalPeers(Trace& trace, std::size_t from) const { mapPeers(trace, from, members_); }

} // namespace parallel
