#pragma once
// What parterra-view draws over and into its window: the text overlay (stb
// easy-font quads), the composited frame of a parallel run, and the overlay's
// lines of text. Overlay and FramePresenter are made, used and destroyed on
// the thread whose GL context holds them (the window's); they borrow the
// GL function table, which must outlive them.

#include <app/RunConfig.h>

#include <parallel/Codec.h>
#include <parallel/render/ParallelRenderer.h>

#include <terrain/FrameStats.h>
#include <terrain/Image.h>
#include <terrain/gl/GlFunctions.h>
#include <terrain/gl/Palette.h>
#include <terrain/gl/TerrainRenderer.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace app {

// What the overlay shows over a frame: its text (lines split at '\n', each
// wrapped to the window), the compass (heading), the scale bar (metres per
// pixel where the view's centre meets the ground; 0: none) and a legend.
struct OverlayContent {
  std::string text;
  std::optional<double> headingDegrees; // none: no compass
  double metresPerPixel = 0;
  struct Entry {
    std::string label;
    terrain::gl::Rgb colour;
  };
  std::string legendTitle;
  std::vector<Entry> legend; // empty: none
};

// One thing the overlay fills: triangles (x, y pixel pairs, top left) of one colour.
struct OverlayShape {
  terrain::gl::Rgb colour{};
  float alpha = 1;
  std::vector<float> triangles;
};

// The overlay laid out for a window: what it fills, back to front, and the
// box of every line of text (for the tests: nothing outside the window).
struct OverlayLayout {
  std::vector<OverlayShape> shapes;
  std::vector<terrain::ScreenRect> textBoxes;
  float textScale = 2;
};

// The easy-font scale that stays readable: 2 from 1000 px wide, else 1.5.
float overlayTextScale(int width);
// `text`'s lines wrapped at spaces to at most `width` pixels at `scale`
// (a word longer than a line is cut).
std::vector<std::string> wrapText(const std::string& text, int width, float scale);
// Where everything goes in a window of width x height pixels: the text top
// left over a dark panel, the compass bottom right, the scale bar and the
// legend bottom left.
OverlayLayout layoutOverlay(const OverlayContent& content, int width, int height);

// The overlay's drawing: layouts over whatever the framebuffer holds.
class Overlay {
public:
  // The overlay's program; an error if the context cannot build it.
  static terrain::Result<GLuint> buildProgram(const terrain::gl::Functions& gl);
  Overlay(const terrain::gl::Functions& gl, GLuint program);
  // Over whatever the framebuffer of `width` x `height` pixels holds.
  void draw(const OverlayLayout& layout, int width, int height);
  // The window's framebuffer as drawn so far (the overlay included), top row first.
  terrain::Image readWindow(int width, int height) const;

private:
  const terrain::gl::Functions& gl_;
  GLuint program_ = 0, vao_ = 0, vbo_ = 0;
};

// A frame composited by the ranks, shown in the window: uploaded into a
// texture and blitted upside down (the image's rows run top first, GL's
// bottom up).
class FramePresenter {
public:
  FramePresenter(const terrain::gl::Functions& gl, int width, int height);
  ~FramePresenter();
  FramePresenter(const FramePresenter&) = delete;
  FramePresenter& operator=(const FramePresenter&) = delete;
  // Into the window's framebuffer of `fbw` x `fbh` pixels; an image of another size is not shown.
  void present(const terrain::Image& image, int fbw, int fbh) const;

private:
  const terrain::gl::Functions& gl_;
  int width_, height_;
  GLuint texture_ = 0, framebuffer_ = 0;
};

// The overlay's ROI and codec lines for the frame just drawn (empty when
// both are off): what a rank of a parallel run would read back and send.
std::string previewLine(terrain::gl::TerrainRenderer& renderer, int width, int height, bool roi, bool codec,
                        parallel::CodecId codecId);
// The line of what one renderer drew and holds.
std::string frameLine(const terrain::FrameStats& s);
// The line of the triangles each rank draws (or would draw).
std::string trianglesPerRank(int rankCount, std::string_view mode, std::string_view balancer,
                             const std::vector<double>& counts);

// The lines for a frame the ranks of a parallel run drew together (rank 0's
// statistics and every rank's line), and, for scripted runs, the triangles
// each rank drew.
struct ParallelLines {
  std::string text;
  std::vector<double> triangles; // per rank
};
ParallelLines parallelLines(const parallel::ParallelFrame& frame, const RunConfig& config);

} // namespace app
