#pragma once
// RunFlags: the command-line flags of the run configuration, one per key of
// its table (runConfigKeys: flag name, value, help), declared once here for
// every tool, so the tools cannot disagree on a flag's name, its values or
// its checks: a flag's text is set with setRunConfigField, exactly as the
// file's value would be. Flags of keys marked bare (--roi, --complete) take
// no value and set true; the others take one value.
//
// Use: RunFlags flags(cli, defaults); cli.parse(...); flags.applyTo(config).

#include <app/RunConfig.h>

#include <terrain/Result.h>

#include <CLI/CLI.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace app {

// Holds pointers to the options it adds to `cli`, which must outlive it; not
// synchronised: one thread adds, parses and applies.
class RunFlags {
public:
  // Adds a flag for every key but those in `skip`, to `cli`; each flag's
  // help ends with the value it has in `defaults`.
  RunFlags(CLI::App& cli, const RunConfig& defaults, const std::vector<std::string_view>& skip = {});
  // The flags given, over `config`, in the table's order; an error names the
  // flag and leaves the rest unapplied.
  terrain::Result<void> applyTo(RunConfig& config) const;
  // The keys whose flags were given, in the table's order.
  [[nodiscard]] std::vector<RunConfigKey> given() const;

private:
  struct Flag {
    CLI::Option* option = nullptr;
    RunConfigKey key;
  };
  std::vector<Flag> flags_;
};

} // namespace app
