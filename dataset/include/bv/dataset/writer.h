#pragma once
// Writing samples in the location-folder layout that the BatVision V2 and synthetic readers read
// (reader.h), for the dataset generator and for test fixtures. A location folder holds
// `audio/`, `depth/`, `camera/` and the split CSVs; each file is written to a temporary name and
// renamed, so a killed writer leaves either the old file or none under the final name.
//
// File types per format:
//  - Synthetic:    <stem>.wav float32 stereo, <stem>.exr float32 metres (0 invalid), <stem>.png 8-bit.
//  - BatVisionV2:  <stem>.wav 32-bit PCM stereo, <stem>.npy uint16 millimetres (0 invalid; valid
//                  depths rounded to the millimetre and clamped to [1, 65535] mm), <stem>.jpeg.
#include <string>
#include <utility>
#include <vector>

#include "bv/dataset/depth.h"
#include "bv/dataset/reader.h"
#include "bv/io/image_io.h"
#include "bv/sim/audio.h"

namespace bv::dataset {

// One sample's content at file resolution.
struct SampleFiles {
  sim::AudioBuffer audio;  // 2 channels (left, right)
  DepthMap depth;          // metres with mask (invalid pixels are written as 0)
  io::Image8 camera;       // 1 or 3 channels for BatVisionV2 (JPEG); 1, 3 or 4 for synthetic (PNG)
};

// The six location-layout columns in the order the writer emits them: `audio path`,
// `audio file name`, `depth path`, `depth file name`, `camera path`, `camera file name`.
const std::vector<std::string>& locationColumns();

// Writes the three files of `sample` under `locationDir` (creating audio/, depth/, camera/) and
// returns the values of locationColumns() for its CSV row. `format` is BatVisionV2 or Synthetic.
std::vector<std::string> writeLocationSample(DatasetFormat format, const std::string& locationDir,
                                             const std::string& stem, const SampleFiles& sample);

// `<locationDir>/<split>.csv` and its text: locationColumns() followed by `extraColumns`; every
// row holds the six location values followed by one value per extra column.
std::string locationCsvPath(const std::string& locationDir, Split split);
std::string locationCsvText(const std::vector<std::string>& extraColumns,
                            const std::vector<std::vector<std::string>>& rows);
// Writes `<locationDir>/<split>.csv` with locationColumns() followed by `extraColumns`; every row
// holds the six location values followed by one value per extra column.
void writeLocationCsv(const std::string& locationDir, Split split, const std::vector<std::string>& extraColumns,
                      const std::vector<std::vector<std::string>>& rows);

// The uint16 millimetre encoding BatVision V2 uses (rule above), row-major like the map.
std::vector<std::uint16_t> depthToMillimetres(const DepthMap& depth);

}  // namespace bv::dataset
