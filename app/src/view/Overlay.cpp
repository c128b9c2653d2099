#include <app/view/Overlay.h>

#include <parallel/PixelRegion.h>
#include <parallel/Roi.h>

#include <chrono>
#include <sstream>

namespace app {
namespace {

constexpr const char* kVertexShader =
    "#version 450 core\nlayout(location=0) in vec2 p; uniform vec2 uSize;\n"
    "void main(){ gl_Position = vec4(p.x / uSize.x * 2.0 - 1.0, 1.0 - p.y / uSize.y * 2.0, 0, 1); }\n";
constexpr const char* kFragmentShader = "#version 450 core\nuniform vec3 uColour; uniform float uAlpha; out vec4 c;\n"
                                        "void main(){ c = vec4(uColour, uAlpha); }\n";

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

} // namespace

terrain::Result<GLuint> Overlay::buildProgram(const terrain::gl::Functions& gl) {
  return terrain::gl::buildProgram(gl, kVertexShader, kFragmentShader);
}

Overlay::Overlay(const terrain::gl::Functions& gl, GLuint program) : gl_(gl), program_(program) {
  gl.GenVertexArrays(1, &vao_);
  gl.GenBuffers(1, &vbo_);
  gl.BindVertexArray(vao_);
  gl.BindVertexBuffer(0, vbo_, 0, 2 * sizeof(float));
  gl.VertexAttribFormat(0, 2, GL_FLOAT, GL_FALSE, 0);
  gl.VertexAttribBinding(0, 0);
  gl.EnableVertexAttribArray(0);
  gl.BindVertexArray(0);
}

void Overlay::draw(const OverlayLayout& layout, int width, int height) {
  gl_.BindFramebuffer(GL_FRAMEBUFFER, 0); // the window's, whatever a read-back bound
  gl_.Viewport(0, 0, width, height);
  gl_.Disable(GL_DEPTH_TEST);
  gl_.Disable(GL_CULL_FACE); // text quads wind either way
  gl_.Enable(GL_BLEND);
  gl_.BlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  gl_.UseProgram(program_);
  gl_.Uniform2f(gl_.GetUniformLocation(program_, "uSize"), float(width), float(height));
  const GLint colour = gl_.GetUniformLocation(program_, "uColour"), alpha = gl_.GetUniformLocation(program_, "uAlpha");
  gl_.BindVertexArray(vao_);
  gl_.BindBuffer(GL_ARRAY_BUFFER, vbo_);
  for (const OverlayShape& shape : layout.shapes) {
    gl_.Uniform3f(colour, shape.colour[0], shape.colour[1], shape.colour[2]);
    gl_.Uniform1f(alpha, shape.alpha);
    gl_.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(shape.triangles.size() * sizeof(float)), shape.triangles.data(),
                   GL_STREAM_DRAW);
    gl_.DrawArrays(GL_TRIANGLES, 0, GLsizei(shape.triangles.size() / 2));
  }
  gl_.BindVertexArray(0);
  gl_.Disable(GL_BLEND);
}

terrain::Image Overlay::readWindow(int width, int height) const {
  terrain::Image image;
  image.width = width;
  image.height = height;
  std::vector<std::uint8_t> rows(std::size_t(width) * std::size_t(height) * 4);
  gl_.BindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  gl_.ReadBuffer(GL_BACK);
  gl_.PixelStorei(GL_PACK_ALIGNMENT, 1);
  gl_.ReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  image.rgba.resize(rows.size());
  const std::size_t stride = std::size_t(width) * 4;
  for (int y = 0; y < height; ++y) { // GL's rows run bottom up
    std::copy_n(rows.data() + std::size_t(height - 1 - y) * stride, stride,
                image.rgba.data() + std::size_t(y) * stride);
  }
  for (std::size_t i = 3; i < image.rgba.size(); i += 4) {
    image.rgba[i] = 255;
  }
  return image;
}

FramePresenter::FramePresenter(const terrain::gl::Functions& gl, int width, int height)
    : gl_(gl), width_(width), height_(height) {
  gl.GenTextures(1, &texture_);
  gl.BindTexture(GL_TEXTURE_2D, texture_);
  gl.TexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA8, width, height);
  gl.GenFramebuffers(1, &framebuffer_);
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  gl.FramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, texture_, 0);
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, 0);
}

FramePresenter::~FramePresenter() {
  gl_.DeleteFramebuffers(1, &framebuffer_);
  gl_.DeleteTextures(1, &texture_);
}

void FramePresenter::present(const terrain::Image& image, int fbw, int fbh) const {
  if (image.width != width_ || image.height != height_) {
    return;
  }
  gl_.BindTexture(GL_TEXTURE_2D, texture_);
  gl_.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl_.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, image.rgba.data());
  gl_.BindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  gl_.BindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  gl_.BlitFramebuffer(0, 0, width_, height_, 0, fbh, fbw, 0, GL_COLOR_BUFFER_BIT, GL_LINEAR);
  gl_.BindFramebuffer(GL_FRAMEBUFFER, 0);
}

std::string previewLine(terrain::gl::TerrainRenderer& renderer, int width, int height, bool roi, bool codec,
                        parallel::CodecId codecId) {
  std::ostringstream out;
  out.precision(1);
  out << std::fixed;
  const terrain::ScreenRect full{0, 0, width, height};
  std::vector<terrain::ScreenRect> rects{full};
  if (roi) {
    const auto start = std::chrono::steady_clock::now();
    parallel::RegionsOfInterest found =
        parallel::regionsOfInterest(renderer.occupancy(full, parallel::roiBlock), full, width, height);
    rects = std::move(found.rects);
    out << "\nROI: " << rects.size() << " rectangles, " << 100.0 * double(found.pixels) / double(full.area())
        << " % of the frame, " << msSince(start) << " ms";
  }
  if (codec) {
    parallel::PartialImage partial{width, height, {}};
    for (const auto& r : rects) {
      terrain::Image im = renderer.readBack(r, true);
      partial.regions.push_back({r, std::move(im.rgba), std::move(im.depth)});
    }
    double raw = 0;
    for (const auto& r : partial.regions) {
      raw += double(parallel::rawBytes(r));
    }
    const auto start = std::chrono::steady_clock::now();
    const auto bytes = parallel::toBytes(partial, {codecId, {0, 0, 0, 255}});
    const double encodeMs = msSince(start);
    const auto decodeStart = std::chrono::steady_clock::now();
    const auto decoded = parallel::parsePartialImage(bytes);
    const double decodeMs = msSince(decodeStart);
    out << "\ncodec " << parallel::codecFor(codecId).name() << ": ratio "
        << (bytes.empty() ? 0.0 : raw / double(bytes.size())) << ", code " << encodeMs << " ms, decode " << decodeMs
        << " ms" << (decoded ? "" : " (does not decode!)");
  }
  return out.str();
}

std::string frameLine(const terrain::FrameStats& s) {
  std::ostringstream text;
  text.precision(1);
  text << std::fixed << s.triangles << " triangles, max error " << s.maxScreenError << " px, " << s.fetchPending
       << " pending, RAM " << double(s.ramBytes) / 1048576.0 << " MiB, GPU " << double(s.gpuBytes) / 1048576.0
       << " MiB";
  return text.str();
}

std::string trianglesPerRank(int rankCount, std::string_view mode, std::string_view balancer,
                             const std::vector<double>& counts) {
  std::ostringstream text;
  text << rankCount << " ranks, " << mode << ", " << balancer << ": triangles per rank";
  for (const double n : counts) {
    text << " " << std::int64_t(n);
  }
  return text.str();
}

ParallelLines parallelLines(const parallel::ParallelFrame& frame, const RunConfig& config) {
  ParallelLines out;
  double sent = 0, roiPixels = 0;
  std::int64_t substitutions = 0;
  for (const parallel::RankStats& r : frame.ranks) {
    out.triangles.push_back(double(r.frame.triangles));
    sent += double(r.composite.bytesSent);
    roiPixels += double(r.composite.roiPixels);
    substitutions += r.frame.substitutions;
  }
  const terrain::FrameStats& mine = frame.ranks.front().frame;
  const parallel::CompositeStats& composited = frame.ranks.front().composite;
  const int ranks = int(frame.ranks.size());
  const double windows = double(config.width) * double(config.height) *
                         parallel::windowsPerFrame(config.mode, ranks, app::effectiveGroups(config, ranks));
  std::ostringstream text;
  text.precision(1);
  text << std::fixed << frame.ranks.size() << " ranks, " << parallel::modeName(config.mode) << ", " << config.balancer
       << ": frame " << mine.frameMs << " ms wall, " << frame.virtualFrameMs << " ms virtual ("
       << config.linkBandwidth / 1e6 << " MB/s links)\ncompositor " << composited.compositor << ", codec "
       << composited.codec;
  if (composited.codecRatio > 0) {
    text << " (ratio " << composited.codecRatio << ")";
  }
  text << ", read back " << 100.0 * roiPixels / windows << " % of the windows, " << sent / 1e6 << " MB sent, "
       << substitutions << " substitutions\ntriangles per rank:";
  for (const double t : out.triangles) {
    text << " " << std::int64_t(t);
  }
  out.text = text.str();
  return out;
}

} // namespace app
