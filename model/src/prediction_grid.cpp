#include "prediction_grid.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/plot.h"

namespace bv::model {

namespace {

struct Surface {
  cairo_surface_t* surface = nullptr;
  cairo_t* cr = nullptr;
  Surface(int w, int h) {
    surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
    cr = cairo_create(surface);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
  }
  ~Surface() {
    cairo_destroy(cr);
    cairo_surface_destroy(surface);
  }
  Surface(const Surface&) = delete;
  Surface& operator=(const Surface&) = delete;

  void write(const std::string& path) {
    cairo_surface_flush(surface);
    AtomicFile file(path);
    if (cairo_surface_write_to_png(surface, file.tempPath().c_str()) != CAIRO_STATUS_SUCCESS)
      throw IoError("cannot write the PNG", {path});
    file.commit();
  }
};

// Draws an H x W image scaled by `scale` at (x, y); `pixel` maps an index to RGB.
template <typename PixelFn>
void drawImage(Surface& s, int x, int y, int height, int width, int scale, PixelFn pixel) {
  cairo_surface_flush(s.surface);
  unsigned char* data = cairo_image_surface_get_data(s.surface);
  const int stride = cairo_image_surface_get_stride(s.surface);
  const int sw = cairo_image_surface_get_width(s.surface), sh = cairo_image_surface_get_height(s.surface);
  for (int r = 0; r < height * scale; ++r)
    for (int c = 0; c < width * scale; ++c) {
      const int px = x + c, py = y + r;
      if (px < 0 || py < 0 || px >= sw || py >= sh) continue;
      const auto rgb = pixel(static_cast<std::size_t>(r / scale) * width + c / scale);
      auto* p = reinterpret_cast<std::uint32_t*>(data + py * stride) + px;
      *p = (std::uint32_t(rgb[0]) << 16) | (std::uint32_t(rgb[1]) << 8) | rgb[2];
    }
  cairo_surface_mark_dirty(s.surface);
}

void text(Surface& s, double x, double y, const std::string& str, double size = 12) {
  cairo_select_font_face(s.cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(s.cr, size);
  cairo_set_source_rgb(s.cr, 0, 0, 0);
  cairo_move_to(s.cr, x, y);
  cairo_show_text(s.cr, str.c_str());
}

// A vertical colour bar 0 (top) .. maxDepthM (bottom) with ticks in metres.
void colourBar(Surface& s, int x, int y, int height, double maxDepthM) {
  const int barWidth = 16;
  drawImage(s, x, y, height, barWidth, 1, [&](std::size_t i) {
    const double t = static_cast<double>(i / barWidth) / std::max(1, height - 1);
    return plot::depthColour(t);
  });
  const double step = maxDepthM <= 2 ? 0.5 : maxDepthM <= 6 ? 1 : maxDepthM <= 15 ? 2 : maxDepthM <= 40 ? 5 : 10;
  for (double v = 0; v <= maxDepthM + 1e-9; v += step) {
    const double py = y + v / maxDepthM * (height - 1);
    char label[32];
    std::snprintf(label, sizeof label, step < 1 ? "%.1f m" : "%.0f m", v);
    text(s, x + barWidth + 4, py + 4, label, 10);
  }
  text(s, x, y - 6, "depth", 10);
  text(s, x, y + height + 16, "black: no depth", 9);
}

std::array<std::uint8_t, 3> grayPixel(float v) {
  const auto g = static_cast<std::uint8_t>(std::lround(std::clamp(std::isfinite(v) ? v : 0.0f, 0.0f, 1.0f) * 255));
  return {g, g, g};
}

std::array<std::uint8_t, 3> depthPixel(float metres, double maxDepthM) {
  if (!(metres > 0)) return {0, 0, 0};
  return plot::depthColour(metres / maxDepthM);
}

int scaleFor(int size) {
  return std::max(1, 128 / std::max(1, size));
}

}  // namespace

void writePredictionGrid(const std::string& path, const std::string& title, const std::vector<PictureRow>& rows,
                         int height, int width, double maxDepthM) {
  const int scale = scaleFor(std::max(height, width));
  const int cellW = width * scale, cellH = height * scale, gap = 8, top = 40, labelH = 16;
  const int columns = 4;
  const int w = gap + columns * (cellW + gap) + 100;
  const int h = top + static_cast<int>(rows.size()) * (cellH + labelH + gap) + gap;
  Surface s(w, std::max(h, top + 140));
  text(s, gap, 18, title, 13);
  const char* heads[columns] = {"camera (gray)", "depth: truth", "depth: predicted", "gray: predicted"};
  for (int c = 0; c < columns; ++c) text(s, gap + c * (cellW + gap), top - 6, heads[c], 11);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const PictureRow& row = rows[r];
    const int y = top + static_cast<int>(r) * (cellH + labelH + gap);
    drawImage(s, gap, y, height, width, scale, [&](std::size_t i) { return grayPixel(row.camera[i]); });
    drawImage(s, gap + (cellW + gap), y, height, width, scale,
              [&](std::size_t i) { return depthPixel(row.depthTruth[i], maxDepthM); });
    drawImage(s, gap + 2 * (cellW + gap), y, height, width, scale,
              [&](std::size_t i) { return depthPixel(std::max(row.depthPredicted[i], 1e-6f), maxDepthM); });
    drawImage(s, gap + 3 * (cellW + gap), y, height, width, scale,
              [&](std::size_t i) { return grayPixel(row.grayPredicted[i]); });
    text(s, gap, y + cellH + 12, row.label, 10);
  }
  colourBar(s, gap + columns * (cellW + gap), top, std::min(cellH * 2, 256), maxDepthM);
  s.write(path);
}

void writeDepthPicture(const std::string& path, const std::vector<float>& depthMetres, int height, int width,
                       double maxDepthM) {
  const int scale = scaleFor(std::max(height, width));
  Surface s(width * scale + 110, std::max(height * scale, 160) + 40);
  drawImage(s, 4, 24, height, width, scale, [&](std::size_t i) { return depthPixel(depthMetres[i], maxDepthM); });
  colourBar(s, width * scale + 12, 24, std::min(height * scale, 256), maxDepthM);
  s.write(path);
}

void writeGrayPicture(const std::string& path, const std::vector<float>& gray, int height, int width) {
  const int scale = scaleFor(std::max(height, width));  // the size the depth picture shows it at
  Surface s(width * scale, height * scale);
  drawImage(s, 0, 0, height, width, scale, [&](std::size_t i) { return grayPixel(gray[i]); });
  s.write(path);
}

}  // namespace bv::model
