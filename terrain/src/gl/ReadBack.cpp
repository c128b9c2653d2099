// TerrainRenderer's read-back and the region-of-interest mask pass: the
// occupancy of a window's blocks, computed on the GPU in two passes
// (occupancy_cells.frag, occupancy_blocks.frag) and read back as one byte a block.
#include <terrain/gl/TerrainRenderer.h>

#include <algorithm>
#include <cstddef>

namespace terrain::gl {

Image TerrainRenderer::readBack(const ScreenRect& rect, bool depth) const {
  Image out;
  const ScreenRect r{std::clamp(rect.x0, 0, width_), std::clamp(rect.y0, 0, height_), std::clamp(rect.x1, 0, width_),
                     std::clamp(rect.y1, 0, height_)};
  if (r.empty()) {
    return out;
  }
  out.width = r.x1 - r.x0;
  out.height = r.y1 - r.y0;
  const Functions& g = gl_;
  g.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  g.PixelStorei(GL_PACK_ALIGNMENT, 1);
  g.ReadBuffer(GL_COLOR_ATTACHMENT0);
  // GL's rows run bottom-up: read, then flip into top-row-first order.
  const int glY = height_ - r.y1;
  std::vector<std::uint8_t> rows(out.pixels() * 4);
  g.ReadPixels(r.x0, glY, out.width, out.height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  out.rgba.resize(rows.size());
  const std::size_t stride = std::size_t(out.width) * 4;
  for (int j = 0; j < out.height; ++j) {
    std::copy_n(rows.data() + std::size_t(out.height - 1 - j) * stride, stride,
                out.rgba.data() + std::size_t(j) * stride);
  }
  if (depth) {
    std::vector<float> d(out.pixels());
    g.ReadPixels(r.x0, glY, out.width, out.height, GL_DEPTH_COMPONENT, GL_FLOAT, d.data());
    out.depth.resize(d.size());
    const auto w = std::size_t(out.width);
    for (int j = 0; j < out.height; ++j) {
      std::copy_n(d.data() + std::size_t(out.height - 1 - j) * w, w, out.depth.data() + std::size_t(j) * w);
    }
  }
  return out;
}

std::vector<std::uint8_t> TerrainRenderer::occupancy(const ScreenRect& rect, int block) const {
  const ScreenRect r{std::clamp(rect.x0, 0, width_), std::clamp(rect.y0, 0, height_), std::clamp(rect.x1, 0, width_),
                     std::clamp(rect.y1, 0, height_)};
  block = (std::max(block, kMinBlock) + kCell - 1) / kCell * kCell;
  if (r.empty()) {
    return {};
  }
  const int cols = (r.x1 - r.x0 + block - 1) / block, rows = (r.y1 - r.y0 + block - 1) / block;
  const int cellCols = (r.x1 - r.x0 + kCell - 1) / kCell, cellRows = (r.y1 - r.y0 + kCell - 1) / kCell;
  const Functions& g = gl_;
  g.Disable(GL_DEPTH_TEST);
  g.Disable(GL_SCISSOR_TEST);
  g.BindVertexArray(emptyVao_);
  g.ActiveTexture(GL_TEXTURE0);
  g.BindFramebuffer(GL_FRAMEBUFFER, cellFbo_);
  g.Viewport(0, 0, cellCols, cellRows);
  g.UseProgram(cellProgram_);
  g.BindTexture(GL_TEXTURE_2D, depth_);
  g.Uniform4i(uCellWindow_, r.x0, height_ - r.y1, r.x1, height_ - r.y0);
  g.DrawArrays(GL_TRIANGLES, 0, 3);
  g.BindFramebuffer(GL_FRAMEBUFFER, maskFbo_);
  g.Viewport(0, 0, cols, rows);
  g.UseProgram(blockProgram_);
  g.BindTexture(GL_TEXTURE_2D, cells_);
  g.Uniform3i(uBlockCells_, cellCols, cellRows, block / kCell);
  g.Uniform1i(uBlockRows_, rows);
  g.DrawArrays(GL_TRIANGLES, 0, 3);
  g.BindVertexArray(0);
  g.BindTexture(GL_TEXTURE_2D, 0);
  std::vector<std::uint8_t> rowsUp(std::size_t(cols) * std::size_t(rows));
  g.PixelStorei(GL_PACK_ALIGNMENT, 1);
  g.ReadBuffer(GL_COLOR_ATTACHMENT0);
  g.ReadPixels(0, 0, cols, rows, GL_RED, GL_UNSIGNED_BYTE, rowsUp.data());
  g.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  std::vector<std::uint8_t> mask(rowsUp.size());
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      mask[std::size_t(j) * std::size_t(cols) + std::size_t(i)] =
          rowsUp[std::size_t(rows - 1 - j) * std::size_t(cols) + std::size_t(i)] != 0 ? 1 : 0;
    }
  }
  return mask;
}

} // namespace terrain::gl
