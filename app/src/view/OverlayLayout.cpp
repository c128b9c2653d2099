#include <app/view/Overlay.h>

#include <stb_easy_font.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace app {
namespace {

constexpr int kMargin = 8;
constexpr terrain::gl::Rgb kTextColour{1.0f, 1.0f, 0.85f};
constexpr double kPi = 3.14159265358979;

// easy-font draws printable ASCII alone (it indexes its table by the
// byte): anything else, a path's UTF-8 or a tab, is shown as '?'.
std::string printable(std::string s) {
  for (char& c : s) {
    if (c != '\n' && (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126)) {
      c = '?';
    }
  }
  return s;
}

float textWidth(const std::string& s, float scale) {
  std::string shown = printable(s);
  return float(stb_easy_font_width(shown.data())) * scale;
}

// The line's glyphs as triangles at (x, y), top left; returns its box.
terrain::ScreenRect addText(const std::string& text, float x, float y, float scale, std::vector<float>& out) {
  std::string line = printable(text);
  std::vector<char> quads(std::max<std::size_t>(4096, line.size() * 64 * 12));
  const int n = stb_easy_font_print(0, 0, line.data(), nullptr, quads.data(), int(quads.size()));
  for (int q = 0; q < n; ++q) {
    const auto* v = reinterpret_cast<const float*>(quads.data() + std::size_t(q) * 64); // 4 vertices of 16 bytes
    for (const int k : {0, 1, 2, 0, 2, 3}) {
      out.push_back(x + v[k * 4] * scale);
      out.push_back(y + v[k * 4 + 1] * scale);
    }
  }
  const float height = float(stb_easy_font_height(line.data())) * scale;
  return {int(std::floor(x)), int(std::floor(y)), int(std::ceil(x + textWidth(line, scale))),
          int(std::ceil(y + height))};
}

void addRect(float x0, float y0, float x1, float y1, std::vector<float>& out) {
  for (const float v : {x0, y0, x1, y0, x1, y1, x0, y0, x1, y1, x0, y1}) {
    out.push_back(v);
  }
}

// A round length (1, 2 or 5 times a power of ten) of at most `most` metres, and its words.
std::pair<double, std::string> roundLength(double most) {
  double length = std::pow(10.0, std::floor(std::log10(most)));
  for (const double m : {5.0, 2.0}) {
    if (length * m <= most) {
      length *= m;
      break;
    }
  }
  char text[32];
  if (length >= 1000) {
    std::snprintf(text, sizeof text, "%g km", length / 1000);
  } else {
    std::snprintf(text, sizeof text, "%g m", length);
  }
  return {length, text};
}

} // namespace

float overlayTextScale(int width) { return width >= 1000 ? 2.0f : 1.5f; }

std::vector<std::string> wrapText(const std::string& text, int width, float scale) {
  std::vector<std::string> out;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::string current;
    std::istringstream words(line);
    const std::string indent =
        line.substr(0, line.find_first_not_of(' ') == std::string::npos ? 0 : line.find_first_not_of(' '));
    for (std::string word; words >> word;) {
      std::string candidate = current.empty() ? indent + word : current + " " + word;
      if (textWidth(candidate, scale) <= float(width) || current.empty()) {
        current = std::move(candidate);
      } else {
        out.push_back(current);
        current = "  " + word;
      }
      while (textWidth(current, scale) > float(width) && current.size() > 1) { // a word wider than the window
        std::size_t fits = current.size() - 1;
        while (fits > 1 && textWidth(current.substr(0, fits), scale) > float(width)) {
          --fits;
        }
        out.push_back(current.substr(0, fits));
        current = current.substr(fits);
      }
    }
    out.push_back(current);
  }
  return out;
}

OverlayLayout layoutOverlay(const OverlayContent& content, int width, int height) {
  OverlayLayout layout;
  const float scale = overlayTextScale(width);
  layout.textScale = scale;
  const float lineHeight = 12 * scale;
  OverlayShape panel{{0, 0, 0}, 0.45f, {}}, text{kTextColour, 1, {}};
  // The text, top left, down to what the scale bar and the legend (two
  // rows) keep at the bottom; lines beyond are left out, the last kept one
  // saying so.
  std::vector<std::string> lines = wrapText(content.text, width - 2 * kMargin, scale);
  const float bottomKept = (content.metresPerPixel > 0 ? lineHeight + 8 * scale : 0) +
                           (content.legend.empty() ? 0 : 2 * (lineHeight + 2)) + 2 * kMargin;
  const auto fit = std::size_t(std::max(0.0f, (float(height) - bottomKept - kMargin) / lineHeight));
  if (lines.size() > fit) {
    lines.resize(fit);
    if (!lines.empty()) {
      lines.back() = "...";
    }
  }
  float y = kMargin, widest = 0;
  for (const std::string& line : lines) {
    layout.textBoxes.push_back(addText(line, kMargin, y, scale, text.triangles));
    widest = std::max(widest, textWidth(line, scale));
    y += lineHeight;
  }
  if (!lines.empty()) {
    addRect(kMargin / 2.0f, kMargin / 2.0f, std::min(float(width), kMargin * 1.5f + widest), y, panel.triangles);
  }
  std::vector<OverlayShape> marks;
  // The compass, bottom right: north red, south white, turned by the heading.
  if (content.headingDegrees) {
    const float r = 26 * scale / 2, cx = float(width) - kMargin - r, cy = float(height) - kMargin - r;
    addRect(cx - r, cy - r, cx + r, cy + r, panel.triangles);
    const double a = -*content.headingDegrees * kPi / 180.0;
    auto at = [&](double along, double across) { // along the needle (north), across it (east)
      return std::array<float, 2>{float(cx + along * std::sin(a) * r + across * std::cos(a) * r),
                                  float(cy - along * std::cos(a) * r + across * std::sin(a) * r)};
    };
    OverlayShape north{{0.95f, 0.25f, 0.2f}, 1, {}}, south{{0.95f, 0.95f, 0.95f}, 1, {}};
    for (const auto& p : {at(0.62, 0), at(0, -0.2), at(0, 0.2)}) {
      north.triangles.insert(north.triangles.end(), p.begin(), p.end());
    }
    for (const auto& p : {at(-0.62, 0), at(0, -0.2), at(0, 0.2)}) {
      south.triangles.insert(south.triangles.end(), p.begin(), p.end());
    }
    const auto n = at(0.82, 0);
    layout.textBoxes.push_back(addText("N", n[0] - 2.5f * scale, n[1] - 3.5f * scale, scale, text.triangles));
    marks.push_back(std::move(north));
    marks.push_back(std::move(south));
  }
  // The scale bar, bottom left: a round length of at most a fifth of the window.
  float bottom = float(height) - kMargin;
  if (content.metresPerPixel > 0 && std::isfinite(content.metresPerPixel)) {
    const auto [metres, words] = roundLength(content.metresPerPixel * width / 5.0);
    const float pixels = float(metres / content.metresPerPixel), x0 = kMargin, barY = bottom - 4 * scale;
    addRect(x0 - 2, barY - lineHeight - 4, x0 + std::max(pixels, textWidth(words, scale)) + 4, bottom + 2,
            panel.triangles);
    OverlayShape bar{kTextColour, 1, {}};
    addRect(x0, barY, x0 + pixels, barY + 2 * scale, bar.triangles);
    addRect(x0, barY - 3 * scale, x0 + scale, barY + 2 * scale, bar.triangles);
    addRect(x0 + pixels - scale, barY - 3 * scale, x0 + pixels, barY + 2 * scale, bar.triangles);
    layout.textBoxes.push_back(addText(words, x0, barY - lineHeight, scale, text.triangles));
    marks.push_back(std::move(bar));
    bottom = barY - lineHeight - 6;
  }
  // The legend, above the scale bar: a swatch and a label each, wrapped.
  if (!content.legend.empty()) {
    const float swatch = 7 * scale, step = lineHeight + 2;
    const float reserve = content.headingDegrees ? 26 * scale + 2 * kMargin : 0;
    float x = kMargin + textWidth(content.legendTitle + " ", scale), rowY = bottom - step;
    float lx = x, right = x;
    int rowCount = 1;
    for (const OverlayContent::Entry& e : content.legend) { // count the rows first: the legend grows upwards
      const float w = swatch + 3 + textWidth(e.label, scale) + 8;
      if (lx + w > float(width) - reserve && lx > x) {
        ++rowCount;
        lx = x;
      }
      lx += w;
      right = std::max(right, lx);
    }
    rowY = bottom - float(rowCount) * step;
    addRect(kMargin / 2.0f, rowY - 2, std::min(right, float(width) - reserve), bottom, panel.triangles);
    layout.textBoxes.push_back(addText(content.legendTitle, kMargin, rowY, scale, text.triangles));
    lx = x;
    for (const OverlayContent::Entry& e : content.legend) {
      const float w = swatch + 3 + textWidth(e.label, scale) + 8;
      if (lx + w > float(width) - reserve && lx > x) {
        rowY += step;
        lx = x;
      }
      OverlayShape s{e.colour, 1, {}};
      addRect(lx, rowY, lx + swatch, rowY + swatch, s.triangles);
      marks.push_back(std::move(s));
      layout.textBoxes.push_back(addText(e.label, lx + swatch + 3, rowY, scale, text.triangles));
      lx += w;
    }
  }
  layout.shapes.push_back(std::move(panel));
  for (OverlayShape& m : marks) {
    layout.shapes.push_back(std::move(m));
  }
  layout.shapes.push_back(std::move(text));
  return layout;
}

} // namespace app
