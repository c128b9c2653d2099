#include <parallel/LinkModel.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <string>
#include <tuple>

namespace parallel {

using terrain::fail;

namespace {

struct RankState {
  double clock = 0;
  std::size_t next = 0; // index of the next event
  double lastOut = 0;   // end of the last transfer this rank posted
};

using Key = std::tuple<int, int, int>; // from, to, tag

std::string describe(const Key& k) {
  return "from rank " + std::to_string(std::get<0>(k)) + " to rank " + std::to_string(std::get<1>(k)) + " with tag " +
         std::to_string(std::get<2>(k));
}

terrain::Result<void> check(const std::vector<Trace>& perRank, const LinkModel& link) {
  if (!(link.bandwidth > 0) || !std::isfinite(link.bandwidth) || !(link.latency >= 0) || !std::isfinite(link.latency)) {
    return fail("link model: bandwidth must be > 0 and latency >= 0, both finite");
  }
  const int n = int(perRank.size());
  for (int r = 0; r < n; ++r) {
    const Trace& t = perRank[std::size_t(r)];
    if (t.rank != r) {
      return fail("replay: trace " + std::to_string(r) + " is rank " + std::to_string(t.rank) + "'s");
    }
    for (std::size_t i = 0; i < t.events.size(); ++i) {
      const TraceEvent& e = t.events[i];
      const bool transfer = e.kind == EventKind::send || e.kind == EventKind::receive;
      if ((transfer && (e.peer < 0 || e.peer >= n || e.bytes < 0)) ||
          (e.kind == EventKind::compute && (!(e.ms >= 0) || !std::isfinite(e.ms)))) {
        return fail("replay: rank " + std::to_string(r) + " event " + std::to_string(i) + " (" + e.stage +
                    ") has a peer outside 0-" + std::to_string(n - 1) + ", negative bytes or a bad time");
      }
    }
  }
  return {};
}

} // namespace

terrain::Result<ReplayResult> replay(const std::vector<Trace>& perRank, const LinkModel& link) {
  if (auto ok = check(perRank, link); !ok) {
    return fail(ok.error());
  }
  const int n = int(perRank.size());
  std::vector<RankState> ranks(std::size_t(n), RankState{});
  std::vector<double> outFree(std::size_t(n), 0.0);
  std::vector<double> inFree(std::size_t(n), 0.0);
  std::map<Key, std::deque<double>> inFlight; // arrival times of messages sent and not yet received

  const auto event = [&](int r) -> const TraceEvent* {
    const Trace& t = perRank[std::size_t(r)];
    const std::size_t i = ranks[std::size_t(r)].next;
    return i < t.events.size() ? &t.events[i] : nullptr;
  };
  const auto runnable = [&](int r) {
    const TraceEvent* e = event(r);
    if (e == nullptr) {
      return false;
    }
    if (e->kind != EventKind::receive) {
      return true;
    }
    const auto it = inFlight.find({e->peer, r, e->tag});
    return it != inFlight.end() && !it->second.empty();
  };

  for (;;) {
    // The runnable rank with the earliest clock, ties to the lower rank:
    // so transfers are posted in order of their posting time.
    int pick = -1;
    for (int r = 0; r < n; ++r) {
      if (runnable(r) && (pick < 0 || ranks[std::size_t(r)].clock < ranks[std::size_t(pick)].clock)) {
        pick = r;
      }
    }
    if (pick < 0) {
      break;
    }
    RankState& s = ranks[std::size_t(pick)];
    const TraceEvent& e = *event(pick);
    switch (e.kind) {
    case EventKind::compute: s.clock += e.ms; break;
    case EventKind::send: {
      double arrival = s.clock;
      if (e.peer != pick) {
        const auto to = std::size_t(e.peer);
        const double start = std::max({s.clock, outFree[std::size_t(pick)], inFree[to]});
        arrival = start + link.transferMs(double(e.bytes));
        outFree[std::size_t(pick)] = arrival;
        inFree[to] = arrival;
        s.lastOut = std::max(s.lastOut, arrival);
      }
      inFlight[{pick, e.peer, e.tag}].push_back(arrival);
      break;
    }
    case EventKind::receive: {
      auto& queue = inFlight[{e.peer, pick, e.tag}];
      s.clock = std::max(s.clock, queue.front());
      queue.pop_front();
      break;
    }
    case EventKind::flush: s.clock = std::max(s.clock, s.lastOut); break;
    }
    ++s.next;
  }

  for (int r = 0; r < n; ++r) {
    if (const TraceEvent* e = event(r); e != nullptr) {
      return fail("replay: rank " + std::to_string(r) + " waits for a message " + describe({e->peer, r, e->tag}) +
                  " that is never sent (event " + std::to_string(ranks[std::size_t(r)].next) + ")");
    }
  }
  for (const auto& [key, queue] : inFlight) {
    if (!queue.empty()) {
      return fail("replay: " + std::to_string(queue.size()) + " message(s) " + describe(key) + " are never received");
    }
  }
  ReplayResult result;
  for (const RankState& s : ranks) {
    result.finishMs.push_back(std::max(s.clock, s.lastOut));
    result.frameMs = std::max(result.frameMs, result.finishMs.back());
  }
  return result;
}

} // namespace parallel
