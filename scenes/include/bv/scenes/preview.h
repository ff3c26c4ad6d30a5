#pragma once
// A top-down plan picture of a scene for a person to check at a glance: floors light grey, walls
// black, windows blue, doors brown, furniture tops coloured by label (higher items drawn over
// lower ones), and rig poses as red discs of the clearance radius with a heading arrow (0.6 m).
// North (+y) is up in the picture, east (+x) to the right. Works for any scene (it reads the
// triangles and their labels, not a floor plan).
#include <string>
#include <vector>

#include "bv/core/math.h"
#include "bv/scenes/scene.h"

namespace bv::scenes {

struct PreviewOptions {
  double pixelsPerMetre = 40.0;
  int maxPixels = 2400;       // the longer side is scaled down to this
  double poseRadiusM = 0.30;  // disc drawn around each pose
};

// RGB pixels, row-major, top row first: #height * #width * 3. A plan also says where it lies:
// the world (x, y) of its bottom-left corner and the metres per pixel.
struct Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
  double originX = 0, originY = 0, metresPerPixel = 0;
};

Image renderPlan(const Scene& scene, const std::vector<RigPose>& poses, const PreviewOptions& options = {});
// Writes a PNG atomically; IoError when writing fails.
void writePng(const Image& image, const std::string& path);
// The plan as a figure (gnuplot): the picture on axes in metres (x east, y north), titled.
void writePlanPng(const Image& plan, const std::string& title, const std::string& path);

}  // namespace bv::scenes
