#include "prediction_grid.h"

#include <algorithm>
#include <cmath>

#include "bv/core/plot.h"
#include "bv/dataset/pictures.h"
#include "bv/io/image_io.h"

namespace bv::model {

namespace {

std::uint8_t grayByte(float v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(std::isfinite(v) ? v : 0.0f, 0.0f, 1.0f) * 255));
}

std::vector<std::uint8_t> grayBytes(const std::vector<float>& v) {
  std::vector<std::uint8_t> out(v.size());
  std::transform(v.begin(), v.end(), out.begin(), grayByte);
  return out;
}

int scaleFor(int size) {
  return std::max(1, 128 / std::max(1, size));
}

}  // namespace

void writePredictionGrid(const std::string& path, const std::string& title, const std::vector<PictureRow>& rows,
                         int height, int width, double maxDepthM) {
  constexpr int kColumns = 4, kPanelWidth = 300;
  const int panelHeight = static_cast<int>(std::lround(kPanelWidth * 0.8 * height / std::max(width, 1))) + 70;
  plot::Figure f(kColumns * kPanelWidth, static_cast<int>(rows.size()) * panelHeight + 40);
  f << "set termoption noenhanced\nset multiplot layout " + std::to_string(rows.size()) + "," +
           std::to_string(kColumns) + " title " + plot::quoted(title) + "\n";
  for (const PictureRow& row : rows) {
    std::vector<float> predicted(row.depthPredicted.size());
    for (std::size_t i = 0; i < predicted.size(); ++i) predicted[i] = std::max(row.depthPredicted[i], 1e-6f);
    dataset::addGrayPanel(f, width, height, grayBytes(row.camera), "camera: " + row.label);
    dataset::addDepthPanel(f, width, height, row.depthTruth, "depth: truth", maxDepthM);
    dataset::addDepthPanel(f, width, height, predicted, "depth: predicted", maxDepthM);
    dataset::addGrayPanel(f, width, height, grayBytes(row.grayPredicted), "gray: predicted");
  }
  f << "unset multiplot\n";
  f.writePng(path);
}

void writeDepthPicture(const std::string& path, const std::vector<float>& depthMetres, int height, int width,
                       double maxDepthM, const std::string& title) {
  dataset::depthFigure(width, height, depthMetres, title, maxDepthM, 320, 700).writePng(path);
}

void writeGrayPicture(const std::string& path, const std::vector<float>& gray, int height, int width) {
  const int scale = scaleFor(std::max(height, width));  // the size the depth picture shows it at
  io::Image8 image;
  image.width = width * scale;
  image.height = height * scale;
  image.channels = 1;
  image.pixels.resize(static_cast<std::size_t>(image.width) * image.height);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      image.pixels[static_cast<std::size_t>(y) * image.width + x] =
          grayByte(gray[static_cast<std::size_t>(y / scale) * width + x / scale]);
  io::writePng(path, image);
}

}  // namespace bv::model
