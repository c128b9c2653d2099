// parterra-predict: the frame time of N nodes predicted from a one-rank
// trace (parallel/ScalingModel.h), for every mode, group size, compositor
// and network; and the model checked against real runs (--validate).

#include <app/Scaling.h>
#include <app/Usage.h>
#include <app/Version.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

int failWith(const std::string& message) {
  std::fprintf(stderr, "parterra-predict: error: %s\n", message.c_str());
  return 1;
}

// "a,b,c" as its items; empty items are refused.
terrain::Result<std::vector<std::string>> items(const std::string& list, const std::string& flag) {
  std::vector<std::string> out;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');) {
    if (item.empty()) {
      return terrain::fail(flag + " " + list + ": an empty item (expected a comma-separated list)");
    }
    out.push_back(item);
  }
  if (out.empty() || list.back() == ',') {
    return terrain::fail(flag + " " + list + ": expected a comma-separated list");
  }
  return out;
}

terrain::Result<app::PredictOptions> optionsOf(const std::string& ranks, const std::string& modes,
                                               const std::string& compositors, const std::string& sizes,
                                               const std::string& bandwidth, double latencyUs) {
  app::PredictOptions o;
  app::RunConfig scratch;
  const auto integers = [](const std::string& list, const std::string& flag,
                           int most) -> terrain::Result<std::vector<int>> {
    auto parts = items(list, flag);
    if (!parts) {
      return terrain::fail(parts.error());
    }
    std::vector<int> out;
    for (const std::string& p : *parts) {
      std::size_t used = 0;
      int v = 0;
      try {
        v = std::stoi(p, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != p.size() || v < 1 || v > most) {
        return terrain::fail(flag + ": \"" + p + "\" (expected integers in 1.." + std::to_string(most) + ")");
      }
      out.push_back(v);
    }
    return out;
  };
  auto n = integers(ranks, "--ranks", 4096);
  auto s = integers(sizes, "--group-sizes", 4096);
  if (!n || !s) {
    return terrain::fail(!n ? n.error() : s.error());
  }
  o.ranks = *n;
  o.groupSizes = *s;
  auto m = items(modes, "--modes");
  if (!m) {
    return terrain::fail(m.error());
  }
  o.modes.clear();
  for (const std::string& name : *m) {
    auto mode = parallel::parseMode(name);
    if (!mode || *mode == parallel::Mode::Single) {
      return terrain::fail("--modes: \"" + name + "\" (expected sort-first, sort-last or hybrid)");
    }
    o.modes.push_back(*mode);
  }
  if (!compositors.empty()) {
    auto c = items(compositors, "--compositors");
    if (!c) {
      return terrain::fail(c.error());
    }
    for (const std::string& name : *c) {
      if (name == "auto") {
        o.compositors.emplace_back(std::nullopt);
        continue;
      }
      auto id = parallel::parseCompositor(name);
      if (!id) {
        return terrain::fail("--compositors: " + id.error());
      }
      o.compositors.emplace_back(*id);
    }
  }
  if (auto set = app::setRunConfigField(scratch, "link.bandwidth", bandwidth); !set) {
    return terrain::fail("--link-bandwidth: " + set.error());
  }
  if (auto set = app::setRunConfigField(scratch, "link.latency_us", std::to_string(latencyUs)); !set) {
    return terrain::fail("--link-latency-us: " + set.error());
  }
  o.link.bandwidth = scratch.linkBandwidth;
  o.link.latency = scratch.linkLatency;
  return o;
}

terrain::Result<void> write(const std::string& path, const std::string& text) {
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial);
    out << text;
    if (!out.flush()) {
      std::remove(partial.c_str());
      return terrain::fail(path + ": cannot be written");
    }
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    std::remove(partial.c_str());
    return terrain::fail(path + ": cannot be written");
  }
  return {};
}

int run(int argc, char** argv) {
  CLI::App cli{"parterra-predict: frame times of N one-core nodes predicted from a one-rank trace (a run of "
               "`mpirun -n 1 parterra-render --mode sort-last --record-set`), for every mode, group size, "
               "compositor and network (doc/scaling.md)."};
  cli.set_version_flag("--version", app::versionText("parterra-predict"),
                       "Print the version, the git commit and the store format, and exit");
  std::string traceDir, ranks = "1,2,3,4,5,6,8,10,16,32,64,128,256", modes = "sort-first,sort-last,hybrid";
  std::string compositors, sizes = "2,4,8,16", bandwidth = "115MB/s", csv;
  double latencyUs = 50;
  std::vector<std::string> validate;
  std::string measured = "virtual";
  cli.add_option("TRACE", traceDir, "The trace: a parterra-render output folder (run.json, stats.jsonl)")->required();
  cli.add_option("--ranks", ranks, "Rank counts to predict, comma-separated")->capture_default_str();
  cli.add_option("--modes", modes, "Modes: sort-first, sort-last, hybrid")->capture_default_str();
  cli.add_option("--compositors", compositors,
                 "Compositors of sort-last and hybrid's groups (default: serial, direct-send, binary-swap, radix-k, "
                 "auto)");
  cli.add_option("--group-sizes", sizes, "Hybrid: ranks per group (where they divide N)")->capture_default_str();
  cli.add_option("--link-bandwidth", bandwidth, "Link bandwidth, e.g. 115MB/s, 1Gbit/s, 10Gbit/s")
      ->capture_default_str();
  cli.add_option("--link-latency-us", latencyUs, "Per-message latency, microseconds")->capture_default_str();
  cli.add_option("--csv", csv, "Also write every cell as CSV to this file (for scenarios/plot-scaling.py)");
  cli.add_option("--validate", validate,
                 "Instead: compare the prediction with these runs' measured frame times (--measured; their output "
                 "folders; the same path, frames, size and threshold as the trace)");
  cli.add_option("--measured", measured,
                 "With --validate: the runs' frame time to compare with: virtual (their CPU times replayed on the link "
                 "model: runs on one machine) or wall (runs on a real or emulated network: scenarios/cluster-1gbit.sh)")
      ->check(CLI::IsMember({"virtual", "wall"}))
      ->capture_default_str();
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app::usageStatus(cli.exit(e)); // the help (0), or the message and 2
  }
  auto trace = app::loadRun(traceDir);
  if (!trace) {
    return failWith(trace.error());
  }
  if (trace->trace.empty()) {
    return failWith(traceDir + "/stats.jsonl: no set_tiles (record the trace with --record-set, under mpirun -n 1)");
  }
  if (!validate.empty()) {
    std::vector<app::RunRecord> runs;
    for (const std::string& dir : validate) {
      auto r = app::loadRun(dir);
      if (!r) {
        return failWith(r.error());
      }
      runs.push_back(std::move(*r));
    }
    double worst = 0;
    auto table = app::validationTable(*trace, runs, &worst,
                                      measured == "wall" ? app::Measured::wall : app::Measured::virtualTime);
    if (!table) {
      return failWith(table.error());
    }
    std::printf("%s\nlargest error: %.1f %%\n", table->c_str(), 100 * worst);
    return 0;
  }
  auto options = optionsOf(ranks, modes, compositors, sizes, bandwidth, latencyUs);
  if (!options) {
    return failWith(options.error());
  }
  auto cells = app::predictAll(trace->trace, *options);
  if (!cells) {
    return failWith(cells.error());
  }
  const parallel::RenderRates rates = parallel::fitRates(trace->trace);
  std::printf("trace %s: %zu frames at %dx%d; rates: %.3g ms per window pixel, %.3g ms per triangle, %.3g ms per "
              "footprint pixel, select %.2f ms\n\n%s",
              traceDir.c_str(), trace->trace.size(), trace->config.width, trace->config.height, rates.msPerWindowPixel,
              rates.msPerTriangle, rates.msPerPixel, rates.selectMs,
              app::predictionTable(*cells, options->ranks).c_str());
  if (!csv.empty()) {
    if (auto written = write(csv, app::predictionCsv(*cells)); !written) {
      return failWith(written.error());
    }
  }
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    return failWith(std::string("unexpected failure: ") + e.what());
  }
}
