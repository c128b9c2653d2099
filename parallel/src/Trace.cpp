#include <parallel/Trace.h>

#include "Bytes.h"
#include "Wire.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace parallel {

using detail::ByteReader;
using detail::ByteWriter;
using terrain::fail;

namespace {

constexpr std::uint16_t version = 1;
// The smallest encoded event: kind, ms, peer, tag, bytes, empty stage name.
constexpr std::size_t minEventBytes = 1 + 8 + 4 + 4 + 8 + 4;

bool printable(const std::string& s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return c >= 0x20 && c < 0x7f; });
}

// Recorded times are never negative or NaN (parseTrace would refuse them).
double duration(double ms) { return ms > 0 && std::isfinite(ms) ? ms : 0.0; }

} // namespace

void Trace::compute(std::string_view stageName, double ms) {
  events.push_back({EventKind::compute, std::string(stageName.substr(0, maxStageName)), duration(ms), -1, -1, 0});
}

void Trace::send(int to, int tag, std::int64_t bytes, double postMs) {
  events.push_back({EventKind::send, std::string(stage::transmit), duration(postMs), to, tag, bytes});
}

void Trace::receive(int from, int tag, std::int64_t bytes, double waitMs) {
  events.push_back({EventKind::receive, std::string(stage::wait), duration(waitMs), from, tag, bytes});
}

void Trace::flush(double ms) {
  events.push_back({EventKind::flush, std::string(stage::transmit), duration(ms), -1, -1, 0});
}

void mapPeers(Trace& trace, std::size_t from, const std::vector<int>& ranks) {
  for (std::size_t i = from; i < trace.events.size(); ++i) {
    TraceEvent& e = trace.events[i];
    if (e.kind == EventKind::send || e.kind == EventKind::receive) {
      e.peer = ranks.at(std::size_t(e.peer));
    }
  }
}

double Trace::stageMs(std::string_view stageName) const {
  double total = 0;
  for (const TraceEvent& e : events) {
    total += e.stage == stageName ? e.ms : 0.0;
  }
  return total;
}

std::vector<std::pair<std::string, double>> Trace::stageTotals() const {
  std::vector<std::pair<std::string, double>> totals;
  for (const TraceEvent& e : events) {
    auto it = std::find_if(totals.begin(), totals.end(), [&](const auto& t) { return t.first == e.stage; });
    if (it == totals.end()) {
      totals.emplace_back(e.stage, e.ms);
    } else {
      it->second += e.ms;
    }
  }
  return totals;
}

std::int64_t Trace::bytesSent() const {
  std::int64_t total = 0;
  for (const TraceEvent& e : events) {
    total += e.kind == EventKind::send ? e.bytes : 0;
  }
  return total;
}

std::int64_t Trace::bytesReceived() const {
  std::int64_t total = 0;
  for (const TraceEvent& e : events) {
    total += e.kind == EventKind::receive ? e.bytes : 0;
  }
  return total;
}

std::vector<std::byte> toBytes(const Trace& trace) {
  std::vector<std::byte> bytes;
  ByteWriter out(bytes);
  detail::WireHeader::put(out, detail::traceMagic, version);
  out.put(std::int32_t{trace.rank});
  out.put(trace.frame);
  out.put(static_cast<std::uint32_t>(trace.events.size()));
  for (const TraceEvent& e : trace.events) {
    out.put(e.kind);
    out.put(e.ms);
    out.put(std::int32_t{e.peer});
    out.put(std::int32_t{e.tag});
    out.put(e.bytes);
    out.putString(e.stage);
  }
  return bytes;
}

terrain::Result<Trace> parseTrace(std::span<const std::byte> bytes) {
  ByteReader in(bytes);
  detail::WireHeader header;
  std::uint32_t count = 0;
  Trace trace;
  if (!header.get(in) || !in.get(trace.rank) || !in.get(trace.frame) || !in.get(count)) {
    return fail("trace: " + std::to_string(bytes.size()) + " bytes, shorter than its header");
  }
  if (!header.is(detail::traceMagic, version)) {
    return fail("trace: not a version " + std::to_string(version) + " trace");
  }
  if (trace.rank < 0) {
    return fail("trace: rank " + std::to_string(trace.rank));
  }
  if (count > in.remaining() / minEventBytes) {
    return fail("trace: " + std::to_string(count) + " events cannot fit in " + std::to_string(in.remaining()) +
                " bytes");
  }
  trace.events.reserve(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    TraceEvent e;
    std::uint8_t kind = 0;
    if (!in.get(kind) || !in.get(e.ms) || !in.get(e.peer) || !in.get(e.tag) || !in.get(e.bytes) ||
        !in.getString(e.stage, maxStageName)) {
      return fail("trace: truncated in event " + std::to_string(i));
    }
    if (kind > std::uint8_t(EventKind::flush) || !std::isfinite(e.ms) || e.ms < 0 || e.peer < -1 || e.tag < -1 ||
        e.bytes < 0 || !printable(e.stage)) {
      return fail("trace: event " + std::to_string(i) + " is damaged");
    }
    e.kind = EventKind(kind);
    trace.events.push_back(std::move(e));
  }
  if (in.remaining() != 0) {
    return fail("trace: " + std::to_string(in.remaining()) + " bytes after the last event");
  }
  return trace;
}

terrain::Result<std::vector<Trace>> gatherTraces(Communicator& comm, const Trace& mine, int root) {
  const auto all = comm.gather(toBytes(mine), root);
  std::vector<Trace> traces;
  traces.reserve(all.size());
  for (std::size_t r = 0; r < all.size(); ++r) {
    auto parsed = parseTrace(all[r]);
    if (!parsed) {
      return fail("trace of rank " + std::to_string(r) + ": " + parsed.error());
    }
    traces.push_back(std::move(parsed).value());
  }
  return traces;
}

} // namespace parallel
