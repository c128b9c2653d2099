// Picking a compositor by name, and `auto`, which picks one of the four by
// replaying each one's plan on the link model.

#include <parallel/Compositor.h>

#include <map>
#include <string>
#include <utility>

namespace parallel {

namespace {

class AutoCompositor final : public Compositor {
public:
  explicit AutoCompositor(const CompositorOptions& options) : options_(options) {}
  std::string_view name() const override { return "auto"; }

  using Compositor::composite;
  terrain::Result<terrain::Image> composite(Communicator& comm, const PartialImage& mine,
                                            const RegionEncoding& encoding, int root, Trace& trace) override {
    return chosen(comm.size(), root).composite(comm, mine, encoding, root, trace);
  }

  std::vector<Trace> plan(int ranks, int root, const ScheduleModel& model) const override {
    return makeCompositor(autoChoice(ranks, root, options_), options_).value()->plan(ranks, root, model);
  }

private:
  Compositor& chosen(int ranks, int root) {
    auto& slot = chosen_[{ranks, root}];
    if (!slot) {
      slot = makeCompositor(autoChoice(ranks, root, options_), options_).value();
    }
    return *slot;
  }

  CompositorOptions options_;
  std::map<std::pair<int, int>, std::unique_ptr<Compositor>> chosen_;
};

} // namespace

std::vector<std::string_view> compositorNames() { return {"serial", "direct-send", "binary-swap", "radix-k", "auto"}; }

std::string_view autoChoice(int ranks, int root, const CompositorOptions& options) {
  const std::unique_ptr<Compositor> candidates[] = {makeSerialCompositor(options), makeDirectSendCompositor(options),
                                                    makeBinarySwapCompositor(options), makeRadixKCompositor(options)};
  std::string_view best = candidates[0]->name();
  double bestMs = 0;
  bool any = false;
  for (const auto& candidate : candidates) {
    const auto replayed = replay(candidate->plan(ranks, root, options.model), options.link);
    if (replayed && (!any || replayed->frameMs < bestMs)) {
      best = candidate->name();
      bestMs = replayed->frameMs;
      any = true;
    }
  }
  return best;
}

std::unique_ptr<Compositor> makeCompositor(CompositorId id, const CompositorOptions& options) {
  switch (id) {
  case CompositorId::serial: return makeSerialCompositor(options);
  case CompositorId::directSend: return makeDirectSendCompositor(options);
  case CompositorId::binarySwap: return makeBinarySwapCompositor(options);
  case CompositorId::radixK: return makeRadixKCompositor(options);
  }
  return nullptr; // not reached: every id is above
}

namespace {

std::string unknownCompositor(std::string_view name) {
  std::string valid;
  for (const std::string_view n : compositorNames()) {
    valid += (valid.empty() ? "" : ", ") + std::string(n);
  }
  return "unknown compositor '" + std::string(name) + "' (valid: " + valid + ")";
}

} // namespace

terrain::Result<CompositorId> parseCompositor(std::string_view name) {
  const std::vector<std::string_view> names = compositorNames();
  for (int i = 0; i < compositorCount; ++i) {
    if (names[std::size_t(i)] == name) {
      return CompositorId(i);
    }
  }
  return terrain::fail(unknownCompositor(name));
}

terrain::Result<std::unique_ptr<Compositor>> makeCompositor(std::string_view name, const CompositorOptions& options) {
  if (name == "auto") {
    return std::unique_ptr<Compositor>(std::make_unique<AutoCompositor>(options));
  }
  auto id = parseCompositor(name);
  if (!id) {
    return terrain::fail(id.error());
  }
  return makeCompositor(*id, options);
}

} // namespace parallel
