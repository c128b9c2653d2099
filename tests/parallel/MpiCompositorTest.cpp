// Every compositor under mpirun against the brute-force reference, plus the
// MpiCommunicator's operations. Each rank regenerates every rank's image
// from the seed, so rank 0 builds the reference itself. Exits 0 when every
// check passed on every rank.

#include "PartialImages.h"

#include <parallel/Compositor.h>
#include <parallel/MpiCommunicator.h>

#include <cstdio>
#include <exception>
#include <string>

namespace {

int failures = 0;

void check(bool ok, int rank, const std::string& what) {
  if (!ok) {
    ++failures;
    std::fprintf(stderr, "rank %d: FAILED: %s\n", rank, what.c_str());
  }
}

std::vector<std::byte> pattern(std::size_t n, int seed) {
  std::vector<std::byte> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = std::byte((i * 131 + std::size_t(seed) * 7) & 0xff);
  }
  return out;
}

void communicatorChecks(parallel::Communicator& comm) {
  const int me = comm.rank();
  const int n = comm.size();
  const int next = (me + 1) % n;
  const int previous = (me + n - 1) % n;
  // Point to point: order within a tag, matching by tag, empty and large messages.
  comm.post(next, 3, pattern(5, me));
  comm.post(next, 4, {});
  comm.post(next, 3, pattern(6 << 20, me)); // 6 MiB: past every eager limit
  check(comm.receive(previous, 4).empty(), me, "empty message");
  check(comm.receive(previous, 3) == pattern(5, previous), me, "first message of tag 3");
  check(comm.receive(previous, 3) == pattern(6 << 20, previous), me, "6 MiB message");
  comm.flush();

  for (const std::size_t size : {std::size_t(0), std::size_t(17), std::size_t(1 << 20)}) {
    std::vector<std::byte> data = me == n - 1 ? pattern(size, 9) : pattern(3, 1);
    comm.broadcast(data, n - 1);
    check(data == pattern(size, 9), me, "broadcast of " + std::to_string(size) + " bytes");
  }
  const auto all = comm.gather(pattern(std::size_t(me) * 1000, me), 0);
  if (me == 0) {
    bool ok = int(all.size()) == n;
    for (int r = 0; ok && r < n; ++r) {
      ok = all[std::size_t(r)] == pattern(std::size_t(r) * 1000, r);
    }
    check(ok, me, "gather in rank order");
  } else {
    check(all.empty(), me, "gather leaves non-root ranks empty");
  }
  check(comm.allOk(true), me, "allOk(true)");
  check(!comm.allOk(me != n - 1), me, "allOk with one false");
  comm.barrier();

  // Over 2 GiB is refused before anything is sent (in the 1-rank run only:
  // the 2 GiB buffer costs a second of page faults per rank).
  if (n == 1) {
    bool refused = false;
    try {
      comm.post(me, 5, std::vector<std::byte>(parallel::maxMessageBytes + 1));
    } catch (const parallel::CommunicatorError&) {
      refused = true;
    }
    check(refused, me, "a message over 2 GiB is refused");
  }
}

void compositorChecks(parallel::Communicator& comm) {
  using parterra::test::Scene;
  const int me = comm.rank();
  const int n = comm.size();
  const std::array<std::uint8_t, 4> sky{10, 20, 30, 255};
  struct Case {
    Scene scene;
    int width;
    int height;
  };
  const Case cases[] = {{Scene::random, 64, 48},  {Scene::random, 7, 5},     {Scene::equalDepth, 9, 4},
                        {Scene::edges, 13, 10},   {Scene::sortFirst, 31, 6}, {Scene::onePixel, 1, 1},
                        {Scene::background, 5, 5}};
  for (const auto name : parallel::compositorNames()) {
    auto compositor = parallel::makeCompositor(name).value();
    for (const Case& c : cases) {
      for (const int root : {0, n - 1}) {
        const std::uint64_t seed = 77;
        std::vector<parallel::PartialImage> images;
        images.reserve(std::size_t(n));
        for (int r = 0; r < n; ++r) {
          images.push_back(parterra::test::partialImage(c.scene, seed, r, n, c.width, c.height));
        }
        parallel::Trace trace;
        trace.rank = me;
        auto result = compositor->composite(comm, images[std::size_t(me)], sky, root, trace);
        const std::string what = std::string(name) + " " + parterra::test::sceneName(c.scene) + " " +
                                 std::to_string(c.width) + "x" + std::to_string(c.height) + " root " +
                                 std::to_string(root);
        check(result.ok(), me, what + ": " + (result.ok() ? "" : result.error()));
        if (!result.ok()) {
          continue;
        }
        if (me == root) {
          const auto difference =
              parterra::test::imageDifference(*result, parterra::test::referenceComposite(images, sky));
          check(difference.empty(), me, what + ": " + difference);
        } else {
          check(result->rgba.empty(), me, what + ": pixels on a non-root rank");
        }
        // Every rank's trace reaches rank 0 and replays.
        const auto traces = parallel::gatherTraces(comm, trace, 0);
        check(traces.ok(), me, what + ": gatherTraces");
        if (me == 0 && traces.ok()) {
          const auto replayed = parallel::replay(*traces);
          check(replayed.ok(), me, what + ": replay: " + (replayed.ok() ? "" : replayed.error()));
        }
      }
    }
  }
}

} // namespace

int main(int argc, char** argv) {
  try {
    parallel::MpiSession session(argc, argv);
    int globalFailures = 0;
    {
      parallel::MpiCommunicator comm;
      communicatorChecks(comm);
      compositorChecks(comm);
      const bool ok = comm.allOk(failures == 0);
      globalFailures = ok ? 0 : 1;
      if (comm.rank() == 0) {
        std::printf("%s: %d ranks, %s\n", argv[0], comm.size(), ok ? "all checks passed" : "FAILED");
      }
    }
    return globalFailures;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "parallel_mpi_tests: %s\n", e.what());
    return 2;
  }
}
