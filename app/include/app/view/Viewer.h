#pragma once
// The viewer's session: every rank opens the store and its renderer, each
// step checked on every rank (Tool::everyRankOk); rank 0 opens the window
// (GLFW), flies the camera from the keys and mouse, and draws, alone or with
// the other ranks (each drawing its share offscreen, app::followFrames),
// showing the frame under a statistics overlay until the window closes or
// --frames are drawn.
//
// On the process's main thread (GLFW's rule), one session per process.

#include <app/Tool.h>
#include <app/view/ViewFlags.h>

namespace app {

// Returns the exit status; a frame that fails under mpirun aborts every rank.
int view(const Tool& tool, const ViewOptions& view);

} // namespace app
