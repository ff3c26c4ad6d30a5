#pragma once
// Image files of the datasets: camera images (JPEG / PNG through stb) and depth maps (single
// channel float32 OpenEXR, metres). Every reader throws bv::InputError naming the file for a
// missing, truncated or undecodable file; every writer writes to a temporary name and renames
// (bv::AtomicFile), so a killed writer never leaves half a file under the target name.
#include <cstdint>
#include <string>
#include <vector>

namespace bv::io {

// An 8-bit image, rows top to bottom, channels interleaved.
struct Image8 {
  int width = 0;
  int height = 0;
  int channels = 0;                  // 1 (gray), 3 (RGB) or 4 (RGBA)
  std::vector<std::uint8_t> pixels;  // height * width * channels

  std::uint8_t at(int x, int y, int c = 0) const {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
};

// A float image with one channel, rows top to bottom.
struct ImageF {
  int width = 0;
  int height = 0;
  std::vector<float> pixels;  // height * width

  float at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * width + x]; }
};

// Reads a JPEG, PNG (8-bit; 16-bit PNGs are reduced to 8 bits by stb), BMP or TGA file with its
// own channel count (1, 2 -> gray+alpha is returned as 2, 3 or 4).
Image8 readImage(const std::string& path);

// 8-bit PNG with 1 (gray), 3 or 4 channels; deterministic bytes for the same pixels.
void writePng(const std::string& path, const Image8& image);
// Baseline JPEG, 1 or 3 channels, quality 1..100 (stb's encoder; deterministic bytes).
void writeJpeg(const std::string& path, const Image8& image, int quality = 95);

// Reads a scanline or tiled OpenEXR file's depth channel as float32: the channel named "Z" if
// present, else the only channel of a one-channel file (any EXR pixel type, converted to float).
// The data window must start at the display window's origin; the image is the data window.
ImageF readExrDepth(const std::string& path);
// Writes a one-channel float32 EXR (channel "Z", ZIP compression, lossless; deterministic bytes).
void writeExrDepth(const std::string& path, const ImageF& depth);

}  // namespace bv::io
