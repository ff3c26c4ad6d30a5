#pragma once
// Pictures of predictions for people to look at, drawn as every picture of the project is
// (dataset/pictures.h through core/plot.h's gnuplot: the one depth palette, near yellow, with a
// colour bar in metres; holes blank): one depth map, the per-validation grid, and grayscale images
// (a plain PNG). Written atomically.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace bv::model {

struct PictureRow {
  std::string label;                  // e.g. the sample's file name
  std::vector<float> camera;          // H x W grayscale in [0, 1] (the camera target)
  std::vector<float> depthTruth;      // H x W metres, 0 invalid
  std::vector<float> depthPredicted;  // H x W metres
  std::vector<float> grayPredicted;   // H x W [0, 1]
};

// One row of panels per picture row: camera, ground-truth depth, predicted depth, predicted
// grayscale; the depth panels' colour bars span 0 .. maxDepthM metres (pass the range worth
// showing: depths beyond it saturate); a title line.
void writePredictionGrid(const std::string& path, const std::string& title, const std::vector<PictureRow>& rows,
                         int height, int width, double maxDepthM);

// One depth map in colour (invalid = 0 left blank) with its colour bar, titled.
void writeDepthPicture(const std::string& path, const std::vector<float>& depthMetres, int height, int width,
                       double maxDepthM, const std::string& title);
// A grayscale image in [0, 1] as an 8-bit PNG, each pixel scaled up to at least 128 on screen.
void writeGrayPicture(const std::string& path, const std::vector<float>& gray, int height, int width);

}  // namespace bv::model
