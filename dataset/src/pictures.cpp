#include "bv/dataset/pictures.h"

#include <algorithm>
#include <cmath>

namespace bv::dataset {
namespace {

// Block means of a row-major image (top row first, as the y axis runs downwards) down to at most `maxColumns` columns
// (the same factor for the rows); `valid` says which source values count.
template <typename T, typename Valid>
std::vector<float> shrink(int width, int height, const std::vector<T>& v, int maxColumns, Valid valid, int* outW,
                          int* outH) {
  const int f = std::max(1, (width + maxColumns - 1) / maxColumns);
  const int w = std::max(1, width / f), h = std::max(1, height / f);
  std::vector<float> out(static_cast<std::size_t>(w) * h);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      double sum = 0;
      int n = 0;
      for (int dr = 0; dr < f; ++dr)
        for (int dc = 0; dc < f; ++dc) {
          const T x = v[static_cast<std::size_t>(r * f + dr) * width + (c * f + dc)];
          if (valid(x)) sum += x, ++n;
        }
      out[static_cast<std::size_t>(r) * w + c] = n > 0 ? static_cast<float>(sum / n) : NAN;
    }
  *outW = w;
  *outH = h;
  return out;
}

void imageAxes(plot::Figure& f, int w, int h, int scale, const std::string& title) {
  f << "set title " + plot::quoted(title) +
           "\nset size ratio -1\nset xlabel 'image column (px)'\nset ylabel 'image row (px)'\n"
    << "unset grid\nset xtics auto\nset ytics auto\n"
    << "set xrange [0:" + std::to_string(w * scale) + "]\nset yrange [" + std::to_string(h * scale) + ":0]\n";
}

std::string imageSource(const std::string& array, int scale) {
  return array + " dx=" + std::to_string(scale) + " dy=" + std::to_string(scale) + " origin=(" +
         plot::number(scale / 2.0) + "," + plot::number(scale / 2.0) + ")";
}

int figureHeight(int figureWidth, int width, int height) {
  return static_cast<int>(std::lround(figureWidth * 0.8 * height / std::max(width, 1))) + 110;
}

}  // namespace

void addDepthPanel(plot::Figure& f, int width, int height, const std::vector<float>& metres, const std::string& title,
                   double maxDepthM, int maxColumns) {
  int w = 0, h = 0;
  const std::vector<float> small = shrink(
      width, height, metres, maxColumns, [](float z) { return z > 0; }, &w, &h);
  double top = maxDepthM;
  if (!(top > 0))
    for (float z : small)
      if (std::isfinite(z)) top = std::max(top, static_cast<double>(z));
  if (!(top > 0)) top = 1;
  const int scale = width / w;
  imageAxes(f, w, h, scale, title);
  const std::string img = f.floatArray(small, w, h);
  f << plot::depthPalette()
    << "set colorbox\nset cbrange [0:" + plot::number(top) + "]\nset cblabel 'depth (m); blank: no depth'\n"
    << "plot " + imageSource(img, scale) + " with image notitle\n";
}

void addGrayPanel(plot::Figure& f, int width, int height, const std::vector<std::uint8_t>& gray,
                  const std::string& title, int maxColumns) {
  int w = 0, h = 0;
  const std::vector<float> small = shrink(
      width, height, gray, maxColumns, [](std::uint8_t) { return true; }, &w, &h);
  const int scale = width / w;
  imageAxes(f, w, h, scale, title);
  const std::string img = f.floatArray(small, w, h);
  f << "set palette gray\nset cbrange [0:255]\nunset colorbox\nplot " + imageSource(img, scale) +
           " with image notitle\n";
}

plot::Figure depthFigure(int width, int height, const std::vector<float>& metres, const std::string& title,
                         double maxDepthM, int maxColumns, int figureWidth) {
  plot::Figure f(figureWidth, figureHeight(figureWidth, width, height));
  addDepthPanel(f, width, height, metres, title, maxDepthM, maxColumns);
  return f;
}

plot::Figure grayFigure(int width, int height, const std::vector<std::uint8_t>& gray, const std::string& title,
                        int maxColumns, int figureWidth) {
  plot::Figure f(figureWidth, figureHeight(figureWidth, width, height));
  addGrayPanel(f, width, height, gray, title, maxColumns);
  return f;
}

}  // namespace bv::dataset
