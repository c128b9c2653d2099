// parterra-view: fly over a tile store in a window (GLFW), with a statistics
// overlay. Under mpirun the ranks draw each frame together, as
// parterra-render's do: rank 0 moves the camera (app/view/Navigator.h), draws its
// share in the window's context and shows the composited frame; the other
// ranks draw theirs offscreen (app/view/Viewer.h). The flags of the run
// configuration come from its table (app/view/ViewFlags.h).

#include <app/RunConfig.h>
#include <app/Tool.h>
#include <app/Version.h>
#include <app/view/ViewFlags.h>
#include <app/view/Viewer.h>

#include <parallel/MpiCommunicator.h>

#include <terrain/Process.h>

#include <CLI/CLI.hpp>

namespace {

int run(int argc, char** argv, parallel::Communicator* comm) {
  const app::Tool tool("parterra-view", comm);
  CLI::App cli{"parterra-view: fly over a tile store in a window; under mpirun the ranks draw each frame together "
               "(rank 0 shows it). Mouse: left drag orbits around the terrain point under the cursor, right or "
               "middle drag pans (the point follows the cursor), the wheel zooms toward the cursor (never into the "
               "ground), a double-click flies to the point, Home flies back to the start. Keys: W/S A/D Q/E move, "
               "arrows turn, Shift faster, 1 wireframe, 2 LOD colours, 3 tile bounds, 4 rank colours (the share "
               "each of N ranks would draw under a balancer that needs no history: static or lod-aware), M full "
               "grids (not adaptive meshes), F freeze the selection, R what region-of-interest read-back and C what "
               "the image codec (--codec) would do with this frame on a rank of a parallel run, K add the camera as "
               "a keyframe (written to --record), Space pause or play --path, comma and period step it, P "
               "screenshot, H the keys in the overlay, Esc quit."};
  cli.set_version_flag("--version", app::versionText("parterra-view"),
                       "Print the version, the git commit and the store format, and exit");
  app::ViewFlags flags(cli, comm != nullptr); // not const: the parse writes into it
  // Every rank reaches each start-up check with its own outcome: an error on
  // one rank ends every rank.
  if (const int status = tool.parse(cli, argc, argv); status >= 0) {
    return status;
  }
  const auto view = flags.resolve(tool.ranks);
  if (!tool.everyRankOk(view ? "" : view.error()) ||
      !tool.agree("run configuration", app::formatRunConfig(view->config))) {
    return 1;
  }
  return app::view(tool, *view);
}

} // namespace

int main(int argc, char** argv) {
  terrain::removePartialsOnSignal("parterra-view"); // a screenshot being written is removed on Ctrl-C
  // Under mpirun the ranks draw each frame together; without it the viewer
  // draws alone, as it always has.
  return parallel::mainUnderMpi(argc, argv, "parterra-view", run);
}
