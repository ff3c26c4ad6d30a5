#pragma once
// Pictures of a sample for people (gnuplot, core/plot.h): a depth map with a colour bar in metres
// (holes left blank), and a grayscale camera image, both on pixel axes.
#include <cstdint>
#include <string>
#include <vector>

#include "bv/core/plot.h"

namespace bv::dataset {

// The panel commands of a depth map and of a grayscale image, appended to `f` (for multiplots):
// they set the ranges, labels and palette they need.
void addDepthPanel(plot::Figure& f, int width, int height, const std::vector<float>& metres, const std::string& title,
                   double maxDepthM = 0, int maxColumns = 320);
void addGrayPanel(plot::Figure& f, int width, int height, const std::vector<std::uint8_t>& gray,
                  const std::string& title, int maxColumns = 320);
// A figure of a depth map (`width` x `height`, row-major, top row first, metres, <= 0 invalid),
// shown at most `maxColumns` columns wide (the mean of each block's valid pixels). maxDepthM 0: the
// map's own maximum.
plot::Figure depthFigure(int width, int height, const std::vector<float>& metres, const std::string& title,
                         double maxDepthM = 0, int maxColumns = 320, int figureWidth = 900);
// A figure of an 8-bit grayscale image (row-major, top row first).
plot::Figure grayFigure(int width, int height, const std::vector<std::uint8_t>& gray, const std::string& title,
                        int maxColumns = 320, int figureWidth = 900);

}  // namespace bv::dataset
