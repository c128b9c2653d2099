#pragma once
// TileCommands: the subcommands of parterra-tile (build, info, verify,
// export, relief, synth), each a struct of its options that adds them to the
// command line and runs on the datatools library. The tool's main builds a
// TileCommands on its CLI::App, parses, and calls run().
//
// One per process, on its main thread; the options it adds point into it, so
// it must outlive the parse.

#include <datatools/Synth.h>
#include <datatools/Tiler.h>

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace app {

class TileCommands {
public:
  explicit TileCommands(CLI::App& cli);
  // Before the parse: an unknown first word (the top level takes only flags)
  // is a mistyped subcommand; prints the error and returns 2, else -1.
  int checkSubcommand(int argc, char** argv) const;
  // After the parse: runs the subcommand given; returns the exit status.
  int run() const;

  // A store to write (build).
  struct Build {
    CLI::App* command = nullptr;
    std::vector<std::string> inputs;
    std::string output, codec = "zstd", memory;
    datatools::TilerOptions options;
    double heightScale = 1, heightOffset = 0, nodata = 0;
    CLI::Option* heightScaleOption = nullptr;
    CLI::Option* heightOffsetOption = nullptr;
    CLI::Option* nodataOption = nullptr;
  };
  // A store to read (info, verify) and what to write from it (export, relief).
  struct Read {
    CLI::App* info = nullptr;
    CLI::App* verify = nullptr;
    CLI::App* exportLevel = nullptr;
    CLI::App* relief = nullptr;
    CLI::App* exportMesh = nullptr;
    double meshError = 1;
    std::string bounds; // export-mesh --bounds W,S,E,N
    std::string store, output;
    bool json = false, force = false;
    int threads = 2, level = -1, maxSide = 2048;
    std::string reliefMode = "tinted", colourFile; // relief
    double azimuth = 315, altitude = 45;
  };
  // A procedural DEM to write (synth).
  struct Synth {
    CLI::App* command = nullptr;
    datatools::SynthOptions options;
    std::string output;
    bool force = false;
  };

private:
  CLI::App& cli_;
  bool quiet_ = false;
  Build build_;
  Read read_;
  Synth synth_;
};

} // namespace app
