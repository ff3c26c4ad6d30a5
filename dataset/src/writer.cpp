#include "bv/dataset/writer.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "bv/core/check.h"
#include "bv/core/fs.h"
#include "bv/io/csv.h"
#include "bv/io/npy.h"

namespace bv::dataset {

const std::vector<std::string>& locationColumns() {
  static const std::vector<std::string> columns = {"audio path",      "audio file name", "depth path",
                                                   "depth file name", "camera path",     "camera file name"};
  return columns;
}

std::vector<std::uint16_t> depthToMillimetres(const DepthMap& depth) {
  BV_CHECK_EQ(depth.valid.size(), depth.metres.size());
  std::vector<std::uint16_t> mm(depth.metres.size(), 0);
  for (std::size_t i = 0; i < mm.size(); ++i)
    if (depth.valid[i])
      mm[i] = static_cast<std::uint16_t>(std::clamp(std::lround(depth.metres[i] * 1000.0), 1L, 65535L));
  return mm;
}

std::vector<std::string> writeLocationSample(DatasetFormat format, const std::string& locationDir,
                                             const std::string& stem, const SampleFiles& sample) {
  BV_CHECK_MSG(format != DatasetFormat::BatVisionV1, "the location layout is BatVision V2's or synthetic");
  BV_CHECK_EQ(sample.audio.channelCount(), 2);
  BV_CHECK_EQ(sample.depth.metres.size(), static_cast<std::size_t>(sample.depth.width) * sample.depth.height);
  const bool bv2 = format == DatasetFormat::BatVisionV2;
  const std::string audioFile = stem + ".wav";
  const std::string depthFile = stem + (bv2 ? ".npy" : ".exr");
  const std::string cameraFile = stem + (bv2 ? ".jpeg" : ".png");
  const std::filesystem::path dir(locationDir);
  for (const char* sub : {"audio", "depth", "camera"}) makeDirectories((dir / sub).string());

  sim::writeWav((dir / "audio" / audioFile).string(), sample.audio,
                bv2 ? sim::SampleFormat::Pcm32 : sim::SampleFormat::Float32);
  if (bv2) {
    io::writeNpy((dir / "depth" / depthFile).string(),
                 {static_cast<std::size_t>(sample.depth.height), static_cast<std::size_t>(sample.depth.width)},
                 depthToMillimetres(sample.depth));
    io::writeJpeg((dir / "camera" / cameraFile).string(), sample.camera);
  } else {
    io::ImageF z;
    z.width = sample.depth.width;
    z.height = sample.depth.height;
    z.pixels = sample.depth.metres;
    for (std::size_t i = 0; i < z.pixels.size(); ++i)
      if (!sample.depth.valid[i]) z.pixels[i] = 0.0f;
    io::writeExrDepth((dir / "depth" / depthFile).string(), z);
    io::writePng((dir / "camera" / cameraFile).string(), sample.camera);
  }
  return {"audio", audioFile, "depth", depthFile, "camera", cameraFile};
}

std::string locationCsvPath(const std::string& locationDir, Split split) {
  return (std::filesystem::path(locationDir) / (std::string(splitName(split)) + ".csv")).string();
}

std::string locationCsvText(const std::vector<std::string>& extraColumns,
                            const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::string> columns = locationColumns();
  columns.insert(columns.end(), extraColumns.begin(), extraColumns.end());
  return io::formatCsv(columns, rows);
}

void writeLocationCsv(const std::string& locationDir, Split split, const std::vector<std::string>& extraColumns,
                      const std::vector<std::vector<std::string>>& rows) {
  makeDirectories(locationDir);
  writeFileAtomic(locationCsvPath(locationDir, split), locationCsvText(extraColumns, rows));
}

}  // namespace bv::dataset
