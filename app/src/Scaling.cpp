#include <app/Scaling.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <functional>

namespace app {

namespace {

using terrain::fail;

terrain::Result<nlohmann::json> readJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    return fail(path + ": cannot be read (expected a parterra-render output folder's file)");
  }
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) {
    return fail(path + ": not JSON");
  }
  return j;
}

// One set_tiles entry: [key, x0, x1, triangles, bytes, pixels].
bool tileOf(const nlohmann::json& j, loadbalance::Tile& t) {
  if (!j.is_array() || j.size() != 6 || !std::all_of(j.begin(), j.end(), [](const auto& v) { return v.is_number(); })) {
    return false;
  }
  t.key = j[0].get<std::uint64_t>();
  t.begin = j[1].get<int>();
  t.end = j[2].get<int>();
  t.triangles = j[3].get<double>();
  t.bytes = j[4].get<double>();
  t.pixels = j[5].get<double>();
  return t.begin <= t.end && t.triangles >= 0 && t.pixels >= 0;
}

double traced(const nlohmann::json& stages, const char* name) {
  const auto it = stages.find(name);
  return it != stages.end() && it->is_number() ? it->get<double>() : 0.0;
}

} // namespace

terrain::Result<RunRecord> loadRun(const std::string& dir) {
  RunRecord run;
  run.dir = dir;
  auto meta = readJson(dir + "/run.json");
  if (!meta) {
    return fail(meta.error());
  }
  if (!meta->contains("config") || !(*meta)["config"].is_string() || !meta->contains("ranks")) {
    return fail(dir + "/run.json: no \"config\" and \"ranks\" (expected parterra-render's run.json)");
  }
  auto config = parseRunConfig((*meta)["config"].get<std::string>(), dir + "/run.json's config");
  if (!config) {
    return fail(config.error());
  }
  run.config = *config;
  run.ranks = (*meta)["ranks"].get<int>();
  const std::string statsPath = dir + "/stats.jsonl";
  std::ifstream in(statsPath);
  if (!in) {
    return fail(statsPath + ": cannot be read");
  }
  int lineNo = 0;
  for (std::string line; std::getline(in, line);) {
    ++lineNo;
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    const std::string where = statsPath + ":" + std::to_string(lineNo);
    if (j.is_discarded() || !j.contains("rank") || !j.contains("frame")) {
      return fail(where + ": not a statistics line");
    }
    if (j["rank"].get<int>() != 0) {
      continue;
    }
    const int frame = j["frame"].get<int>();
    if (frame < 0 || frame > 10000000) {
      return fail(where + ": frame " + std::to_string(frame));
    }
    if (run.virtualMs.size() <= std::size_t(frame)) {
      run.virtualMs.resize(std::size_t(frame) + 1, 0.0);
      run.wallMs.resize(std::size_t(frame) + 1, 0.0);
    }
    run.virtualMs[std::size_t(frame)] = j.value("virtual_frame_ms", 0.0);
    run.wallMs[std::size_t(frame)] = j.value("frame_ms", 0.0);
    if (!j.contains("set_tiles")) {
      continue;
    }
    parallel::TraceFrame f;
    f.frame = frame;
    f.width = run.config.width;
    f.height = run.config.height;
    for (const auto& t : j["set_tiles"]) {
      loadbalance::Tile tile;
      if (!tileOf(t, tile)) {
        return fail(where + ": set_tiles entry " + t.dump() +
                    " (expected [key, x0, x1, triangles, bytes, pixels] with x0 <= x1)");
      }
      f.tiles.push_back(tile);
    }
    const nlohmann::json stages = j.value("traced_ms", nlohmann::json::object());
    f.selectMs = traced(stages, "select") + traced(stages, "balance");
    f.clearMs = traced(stages, "clear");
    f.assembleMs = traced(stages, "assemble");
    for (const char* s : {"fetch", "upload", "clear", "draw", "roi", "readback"}) {
      f.renderMs += traced(stages, s);
    }
    run.trace.push_back(std::move(f));
  }
  return run;
}

terrain::Result<parallel::Scenario> scenarioOf(const RunRecord& run) {
  parallel::Scenario s;
  const RunConfig& c = run.config;
  s.mode = c.mode;
  s.ranks = run.ranks;
  s.groups = effectiveGroups(c, run.ranks);
  if (c.compositor != "auto") {
    auto id = parallel::parseCompositor(c.compositor);
    if (!id) {
      return fail(run.dir + ": " + id.error());
    }
    s.compositor = *id;
  }
  auto balancer = loadbalance::parseBalancer(c.balancer);
  if (!balancer) {
    return fail(run.dir + ": " + balancer.error());
  }
  s.balancer = *balancer;
  s.tileParts = c.tileParts;
  s.link.bandwidth = c.linkBandwidth;
  s.link.latency = c.linkLatency;
  if (s.compositor == parallel::CompositorId::radixK) {
    // The factors the run's radix-k took: the link model's on the compositing alone (radixKFactors).
    parallel::CompositorOptions co;
    co.link = s.link;
    co.model.width = s.mode == parallel::Mode::Hybrid ? std::max(1, c.width / s.groups) : c.width;
    co.model.height = c.height;
    co.rootDepth = false;
    const int ranks = s.mode == parallel::Mode::Hybrid ? s.ranks / s.groups : s.ranks;
    s.radices = ranks > 1 ? parallel::radixKFactors(ranks, 0, co) : std::vector<int>{};
  }
  if (c.roi || c.codec != "none") {
    return fail(run.dir + ": roi = " + std::string(c.roi ? "true" : "false") + ", codec = \"" + c.codec +
                "\": the scaling model sends raw full windows (expected roi = false, codec = \"none\")");
  }
  return s;
}

double medianOver(const std::vector<parallel::TraceFrame>& frames,
                  const std::function<double(const parallel::TraceFrame&)>& f) {
  std::vector<double> v;
  for (const parallel::TraceFrame& frame : frames) {
    if (frames.size() <= 2 || frame.frame != 0) {
      v.push_back(f(frame));
    }
  }
  if (v.empty()) {
    return 0;
  }
  std::sort(v.begin(), v.end());
  return v.size() % 2 == 1 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

} // namespace app

namespace app {

namespace {

std::string rowName(const parallel::Scenario& s, int groupSize) {
  std::string row(parallel::modeName(s.mode));
  if (s.mode == parallel::Mode::Hybrid) {
    row += " " + std::to_string(groupSize) + "/group";
  }
  if (parallel::composites(s.mode)) {
    row += " " + std::string(s.compositor ? parallel::compositorNames()[std::size_t(*s.compositor)] : "auto");
  }
  return row;
}

std::string fixed(double v, int digits) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

} // namespace

terrain::Result<std::vector<PredictedCell>> predictAll(const std::vector<parallel::TraceFrame>& trace,
                                                       const PredictOptions& options) {
  if (trace.empty()) {
    return fail("the trace has no frames with set_tiles (record it with --record-set on one rank)");
  }
  const parallel::RenderRates rates = fitRates(trace);
  std::vector<std::optional<parallel::CompositorId>> compositors = options.compositors;
  if (compositors.empty()) {
    for (int id = 0; id < parallel::compositorCount; ++id) {
      compositors.emplace_back(parallel::CompositorId(id));
    }
    compositors.emplace_back(std::nullopt);
  }
  std::vector<PredictedCell> cells;
  for (const parallel::Mode mode : options.modes) {
    for (const int n : options.ranks) {
      std::vector<int> sizes{1};
      if (mode == parallel::Mode::Hybrid) {
        sizes.clear();
        for (const int size : options.groupSizes) {
          if (size > 1 && size < n && n % size == 0) {
            sizes.push_back(size);
          }
        }
      }
      const bool oneCompositor = !parallel::composites(mode);
      for (const int size : sizes) {
        for (std::size_t c = 0; c < (oneCompositor ? 1 : compositors.size()); ++c) {
          parallel::Scenario s;
          s.mode = mode;
          s.ranks = n;
          s.groups = mode == parallel::Mode::Hybrid ? n / size : 1;
          s.compositor = oneCompositor ? std::nullopt : compositors[c];
          s.balancer = options.balancer;
          s.tileParts = options.tileParts;
          s.link = options.link;
          if (mode == parallel::Mode::Single && n != 1) {
            continue;
          }
          PredictedCell cell;
          cell.scenario = s;
          cell.row = rowName(s, size);
          std::vector<parallel::Prediction> perFrame;
          for (const parallel::TraceFrame& f : trace) {
            auto p = predict(f, rates, s);
            if (!p) {
              return fail(describe(s) + ": " + p.error());
            }
            perFrame.push_back(*p);
            cell.compositor = p->compositor;
          }
          const auto at = [&](auto field) {
            return medianOver(
                trace, [&](const parallel::TraceFrame& f) { return field(perFrame[std::size_t(&f - trace.data())]); });
          };
          cell.frameMs = at([](const parallel::Prediction& p) { return p.frameMs; });
          cell.drawMs = at([](const parallel::Prediction& p) { return p.drawMs; });
          cell.bytesSent = at([](const parallel::Prediction& p) { return p.bytesSent; });
          cells.push_back(std::move(cell));
        }
      }
    }
  }
  return cells;
}

std::string predictionTable(const std::vector<PredictedCell>& cells, const std::vector<int>& ranks) {
  std::vector<std::string> rows;
  for (const PredictedCell& c : cells) {
    if (std::find(rows.begin(), rows.end(), c.row) == rows.end()) {
      rows.push_back(c.row);
    }
  }
  const auto cellAt = [&](const std::string& row, int n) -> const PredictedCell* {
    for (const PredictedCell& c : cells) {
      if (c.row == row && c.scenario.ranks == n) {
        return &c;
      }
    }
    return nullptr;
  };
  std::string out = "| fps (virtual) |";
  std::string rule = "|---|";
  for (const int n : ranks) {
    out += " " + std::to_string(n) + " |";
    rule += "---|";
  }
  out += "\n" + rule + "\n";
  for (const std::string& row : rows) {
    out += "| " + row + " |";
    for (const int n : ranks) {
      const PredictedCell* c = cellAt(row, n);
      out += c != nullptr ? " " + fixed(1e3 / c->frameMs, 1) + " |" : " |";
    }
    out += "\n";
  }
  // Drawing only, per mode: the slowest rank (the same for every compositor).
  std::vector<std::string> modes;
  for (const PredictedCell& c : cells) {
    const std::string m(parallel::modeName(c.scenario.mode));
    if (c.scenario.mode != parallel::Mode::Hybrid && std::find(modes.begin(), modes.end(), m) == modes.end()) {
      modes.push_back(m);
    }
  }
  for (const std::string& m : modes) {
    out += "| " + m + ", drawing only |";
    for (const int n : ranks) {
      const PredictedCell* found = nullptr;
      for (const PredictedCell& c : cells) {
        found = found == nullptr && parallel::modeName(c.scenario.mode) == m && c.scenario.ranks == n ? &c : found;
      }
      out += found != nullptr ? " " + fixed(1e3 / found->drawMs, 1) + " |" : " |";
    }
    out += "\n";
  }
  out += "| **best** |";
  for (const int n : ranks) {
    const PredictedCell* best = nullptr;
    for (const PredictedCell& c : cells) {
      if (c.scenario.ranks == n && (best == nullptr || c.frameMs < best->frameMs)) {
        best = &c;
      }
    }
    out += best != nullptr ? " " + fixed(1e3 / best->frameMs, 1) + " " + best->row + " |" : " |";
  }
  return out + "\n";
}

std::string predictionCsv(const std::vector<PredictedCell>& cells) {
  std::string out = "row,mode,ranks,groups,compositor,frame_ms,draw_ms,fps,bytes_sent\n";
  for (const PredictedCell& c : cells) {
    out += c.row + "," + std::string(parallel::modeName(c.scenario.mode)) + "," + std::to_string(c.scenario.ranks) +
           "," + std::to_string(c.scenario.groups) + "," + c.compositor + "," + fixed(c.frameMs, 3) + "," +
           fixed(c.drawMs, 3) + "," + fixed(1e3 / c.frameMs, 3) + "," + fixed(c.bytesSent, 0) + "\n";
  }
  return out;
}

terrain::Result<std::string> validationTable(const RunRecord& trace, const std::vector<RunRecord>& runs,
                                             double* worstError, Measured measured) {
  if (trace.trace.empty()) {
    return fail(trace.dir + ": no frames with set_tiles (record the trace with --record-set)");
  }
  const parallel::RenderRates rates = fitRates(trace.trace);
  std::string out = std::string("| run | ranks | configuration | measured ") +
                    (measured == Measured::wall ? "wall" : "virtual") +
                    " (ms) | predicted (ms) | error |\n"
                    "|---|---|---|---|---|---|\n";
  double worst = 0;
  for (const RunRecord& run : runs) {
    const RunConfig& a = trace.config;
    const RunConfig& b = run.config;
    if (a.path != b.path || a.frames != b.frames || a.width != b.width || a.height != b.height ||
        a.threshold != b.threshold) {
      return fail(run.dir + ": flew other frames than the trace " + trace.dir +
                  " (expected the same render.path, frames, size and threshold)");
    }
    auto s = scenarioOf(run);
    if (!s) {
      return fail(s.error());
    }
    std::vector<double> predicted(run.virtualMs.size(), 0.0);
    for (const parallel::TraceFrame& f : trace.trace) {
      auto p = predict(f, rates, *s);
      if (!p) {
        return fail(run.dir + ": " + p.error());
      }
      if (std::size_t(f.frame) < predicted.size()) {
        predicted[std::size_t(f.frame)] = p->frameMs;
      }
    }
    const std::vector<double>& times = measured == Measured::wall ? run.wallMs : run.virtualMs;
    const double took = medianOver(trace.trace, [&](const parallel::TraceFrame& f) {
      return std::size_t(f.frame) < times.size() ? times[std::size_t(f.frame)] : 0.0;
    });
    const double model = medianOver(trace.trace, [&](const parallel::TraceFrame& f) {
      return predicted[std::size_t(std::min<std::size_t>(std::size_t(f.frame), predicted.size() - 1))];
    });
    const double error = took > 0 ? (model - took) / took : 0.0;
    worst = std::max(worst, std::abs(error));
    std::string name = run.dir;
    while (name.size() > 1 && name.back() == '/') {
      name.pop_back();
    }
    name = name.substr(name.find_last_of('/') + 1);
    out += "| " + name + " | " + std::to_string(run.ranks) + " | " + describe(*s) + " | " + fixed(took, 1) + " | " +
           fixed(model, 1) + " | " + (error >= 0 ? "+" : "") + fixed(100 * error, 1) + " % |\n";
  }
  if (worstError != nullptr) {
    *worstError = worst;
  }
  return out;
}

} // namespace app
