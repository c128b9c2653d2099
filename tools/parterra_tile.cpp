// parterra-tile: make, inspect, verify and export quadtree LOD tile stores
// (the subcommands: app/TileCommands.h).

#include <app/TileCommands.h>
#include <app/Usage.h>
#include <app/Version.h>

#include <terrain/Process.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <new>
#include <string>
#include <system_error>

namespace {

int failWith(const std::string& message) {
  std::fprintf(stderr, "parterra-tile: error: %s\n", message.c_str());
  return 1;
}

int run(int argc, char** argv) {
  CLI::App cli{"parterra-tile: turn DEM rasters (SRTM .hgt, GeoTIFF, 16-bit PNG, anything GDAL reads) into a "
               "quadtree LOD tile store, and inspect, verify and export stores."};
  cli.set_version_flag("--version", app::versionText("parterra-tile"),
                       "Print the version, the git commit and the store format, and exit");
  app::TileCommands commands(cli); // not const: the parse writes into it
  if (const int status = commands.checkSubcommand(argc, argv); status >= 0) {
    return status;
  }
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app::usageStatus(cli.exit(e)); // the help (0), or the message and 2
  }
  return commands.run();
}

} // namespace

// The boundary: a resource failure anywhere (memory, threads) ends the tool
// with one line, after the unwinding has removed what it was writing.
int main(int argc, char** argv) {
  terrain::fitAllocatorToAddressSpaceLimit();
  terrain::removePartialsOnSignal("parterra-tile"); // first: before any thread starts
  try {
    return run(argc, argv);
  } catch (const std::bad_alloc&) {
    return failWith("out of memory (the process limit, ulimit -v or the cgroup, is below what this needs: lower "
                    "--memory or --threads, or raise the limit); nothing was left half-written");
  } catch (const std::system_error& e) {
    return failWith(std::string("the system refused a resource: ") + e.what() +
                    " (a process or memory limit?); nothing was left half-written");
  } catch (const std::exception& e) {
    return failWith(std::string("unexpected failure: ") + e.what());
  }
}
