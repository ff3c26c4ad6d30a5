#include "bv/io/image_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include "bv/core/error.h"
#include "bv/core/fs.h"

#include "../temp_dir.h"

namespace bv::io {
namespace {

Image8 gradient(int w, int h, int channels) {
  Image8 im;
  im.width = w;
  im.height = h;
  im.channels = channels;
  im.pixels.resize(static_cast<std::size_t>(w) * h * channels);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c)
        im.pixels[(static_cast<std::size_t>(y) * w + x) * channels + c] =
            static_cast<std::uint8_t>((x * 3 + y * 2 + c * 40) % 256);
  return im;
}

void expectErrorNaming(const std::function<void()>& f, const std::string& path, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error for " << path;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

void truncateFile(const std::string& from, const std::string& to, std::size_t keep) {
  const std::string bytes = readFile(from);
  std::ofstream(to, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(std::min(keep, bytes.size())));
}

TEST(ImageIo, PngRoundTripsExactlyForGrayRgbRgba) {
  testing::TempDir dir;
  for (int channels : {1, 3, 4}) {
    const Image8 im = gradient(37, 23, channels);
    const std::string path = dir.file("im" + std::to_string(channels) + ".png");
    writePng(path, im);
    const Image8 back = readImage(path);
    EXPECT_EQ(back.width, 37);
    EXPECT_EQ(back.height, 23);
    EXPECT_EQ(back.channels, channels);
    EXPECT_EQ(back.pixels, im.pixels);
    // Deterministic bytes: the generator's checksums rely on it.
    writePng(path + ".again.png", im);
    EXPECT_EQ(fileChecksum(path), fileChecksum(path + ".again.png"));
  }
  EXPECT_TRUE(std::filesystem::directory_iterator(dir.path()) != std::filesystem::directory_iterator());
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << "temporary left behind: " << e.path();
}

TEST(ImageIo, JpegRoundTripIsCloseAndTruncationIsDetected) {
  testing::TempDir dir;
  const Image8 im = gradient(64, 48, 3);
  writeJpeg(dir.file("a.jpeg"), im, 95);
  const Image8 back = readImage(dir.file("a.jpeg"));
  ASSERT_EQ(back.width, 64);
  ASSERT_EQ(back.height, 48);
  ASSERT_EQ(back.channels, 3);
  double err = 0;
  for (std::size_t i = 0; i < im.pixels.size(); ++i) err += std::abs(int(im.pixels[i]) - int(back.pixels[i]));
  EXPECT_LT(err / im.pixels.size(), 3.0);  // quality 95 on a smooth gradient: mean error of a few levels
  const std::size_t size = readFile(dir.file("a.jpeg")).size();
  truncateFile(dir.file("a.jpeg"), dir.file("cut.jpeg"), size * 2 / 3);
  expectErrorNaming([&] { readImage(dir.file("cut.jpeg")); }, dir.file("cut.jpeg"), "truncated JPEG");
  truncateFile(dir.file("a.jpeg"), dir.file("cut2.jpeg"), size - 2);  // only the end-of-image marker gone
  expectErrorNaming([&] { readImage(dir.file("cut2.jpeg")); }, dir.file("cut2.jpeg"), "truncated JPEG");
}

TEST(ImageIo, ReadsTheRealBatVisionV2Camera) {
  const std::string path = std::string(BV_REAL_SAMPLE_DIR) + "/camera_47.jpeg";
  if (!fileExists(path)) FAIL() << "the real BatVision V2 sample the repo ships is missing: " << path;
  const Image8 im = readImage(path);
  EXPECT_EQ(im.width, 1280);
  EXPECT_EQ(im.height, 720);
  EXPECT_EQ(im.channels, 3);
}

TEST(ImageIo, BadImagesNameTheFile) {
  testing::TempDir dir;
  expectErrorNaming([&] { readImage(dir.file("none.png")); }, dir.file("none.png"), "does not exist");
  writeFileAtomic(dir.file("junk.png"), "this is not an image");
  expectErrorNaming([&] { readImage(dir.file("junk.png")); }, dir.file("junk.png"), "cannot decode image");
  writePng(dir.file("ok.png"), gradient(40, 40, 3));
  truncateFile(dir.file("ok.png"), dir.file("cut.png"), 60);
  expectErrorNaming([&] { readImage(dir.file("cut.png")); }, dir.file("cut.png"), "cannot decode image");
}

TEST(ImageIo, ExrDepthRoundTripsBitExactlyWithZerosAndIsDeterministic) {
  testing::TempDir dir;
  ImageF z;
  z.width = 33;
  z.height = 17;
  for (int i = 0; i < 33 * 17; ++i) z.pixels.push_back(i % 7 == 0 ? 0.0f : 0.1f + 0.01234567f * static_cast<float>(i));
  writeExrDepth(dir.file("d.exr"), z);
  const ImageF back = readExrDepth(dir.file("d.exr"));
  EXPECT_EQ(back.width, 33);
  EXPECT_EQ(back.height, 17);
  EXPECT_EQ(back.pixels, z.pixels);
  writeExrDepth(dir.file("d2.exr"), z);
  EXPECT_EQ(fileChecksum(dir.file("d.exr")), fileChecksum(dir.file("d2.exr")));
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << "temporary left behind: " << e.path();
}

TEST(ImageIo, BadExrFilesNameTheFile) {
  testing::TempDir dir;
  expectErrorNaming([&] { readExrDepth(dir.file("none.exr")); }, dir.file("none.exr"), "does not exist");
  writeFileAtomic(dir.file("junk.exr"), std::string(100, 'x'));
  expectErrorNaming([&] { readExrDepth(dir.file("junk.exr")); }, dir.file("junk.exr"), "cannot read EXR");
  ImageF z;
  z.width = 64;
  z.height = 64;
  for (int i = 0; i < 64 * 64; ++i) z.pixels.push_back(std::sin(0.37f * i) * 3 + 4);  // poorly compressible
  writeExrDepth(dir.file("ok.exr"), z);
  const std::size_t size = readFile(dir.file("ok.exr")).size();
  truncateFile(dir.file("ok.exr"), dir.file("cut.exr"), size / 2);
  expectErrorNaming([&] { readExrDepth(dir.file("cut.exr")); }, dir.file("cut.exr"), "EXR");
}

}  // namespace
}  // namespace bv::io
