#include <app/RunFlags.h>

#include <algorithm>

namespace app {

RunFlags::RunFlags(CLI::App& cli, const RunConfig& defaults, const std::vector<std::string_view>& skip) {
  for (const RunConfigKey& k : runConfigKeys()) {
    if (k.flag.empty() || std::find(skip.begin(), skip.end(), k.key) != skip.end()) {
      continue;
    }
    const std::string name = "--" + std::string(k.flag);
    const std::string value = runConfigValue(defaults, k.key);
    std::string help(k.help);
    if (!k.bare) {
      help += " (" + (value.empty() ? std::string("none") : value) + ")";
    }
    CLI::Option* option = k.bare ? cli.add_flag(name)->description(help)
                                 : cli.add_option(name)->description(help)->type_name(std::string(k.value));
    flags_.push_back({option, k});
  }
}

terrain::Result<void> RunFlags::applyTo(RunConfig& config) const {
  for (const Flag& f : flags_) {
    if (f.option->count() == 0) {
      continue;
    }
    const std::string text = f.key.bare ? "true" : f.option->results().back();
    if (auto set = setRunConfigField(config, f.key.key, text); !set) {
      return terrain::fail(f.option->get_name() + ": " + set.error());
    }
  }
  return {};
}

std::vector<RunConfigKey> RunFlags::given() const {
  std::vector<RunConfigKey> keys;
  for (const Flag& f : flags_) {
    if (f.option->count() > 0) {
      keys.push_back(f.key);
    }
  }
  return keys;
}

} // namespace app
