#pragma once
// Pictures of predictions for people to look at (cairo): depth in colour (core/plot.h's depth
// palette, near yellow) with a labelled colour bar in metres, grayscale images, and the per-epoch validation grid.
// Written atomically as PNG.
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

// Columns: camera, ground-truth depth, predicted depth, predicted grayscale; a colour bar 0 ..
// maxDepthM labelled in metres (pass the range worth showing: depths beyond it saturate); a title
// line. Pixels are scaled up to at least 128 on screen.
void writePredictionGrid(const std::string& path, const std::string& title, const std::vector<PictureRow>& rows,
                         int height, int width, double maxDepthM);

// One depth map in colour (invalid = 0 drawn black) with its colour bar.
void writeDepthPicture(const std::string& path, const std::vector<float>& depthMetres, int height, int width,
                       double maxDepthM);
// A grayscale image in [0, 1] as an 8-bit PNG.
void writeGrayPicture(const std::string& path, const std::vector<float>& gray, int height, int width);

}  // namespace bv::model
