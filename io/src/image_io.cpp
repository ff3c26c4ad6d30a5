#include "bv/io/image_io.h"

// libstb (Debian's libstb.so) carries the stb_image and stb_image_write implementations; only
// the declarations are included here, so no *_IMPLEMENTATION macro may be defined.
#include <Imath/ImathBox.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <stb_image.h>
#include <stb_image_write.h>

#include <cstring>
#include <limits>
#include <memory>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::io {
namespace {

struct StbFree {
  void operator()(unsigned char* p) const { stbi_image_free(p); }
};

// stb_image decodes a truncated JPEG without complaint (the missing blocks come out gray), so the
// marker structure is walked first: segments by their lengths, entropy-coded data up to the next
// marker, until the end-of-image marker. Returns an empty string when the stream is complete.
std::string jpegStructureProblem(const std::string& bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::size_t n = bytes.size();
  std::size_t i = 2;  // after SOI
  bool sawScan = false;
  while (i + 1 < n) {
    if (b[i] != 0xff) return "corrupt JPEG: expected a marker at byte " + std::to_string(i);
    const unsigned marker = b[i + 1];
    if (marker == 0xff) {  // fill byte
      ++i;
      continue;
    }
    i += 2;
    if (marker == 0xd9) return sawScan ? "" : "JPEG ends before any image data";
    if (marker == 0x01 || (marker >= 0xd0 && marker <= 0xd7)) continue;  // no length
    if (i + 2 > n) break;
    const std::size_t length = (static_cast<std::size_t>(b[i]) << 8) | b[i + 1];
    if (length < 2) return "corrupt JPEG: segment length " + std::to_string(length) + " at byte " + std::to_string(i);
    i += length;
    if (i > n) break;
    if (marker == 0xda) {
      sawScan = true;
      // Entropy-coded data: 0xff is followed by 0x00 (stuffing) or a restart marker inside it.
      while (i + 1 < n && !(b[i] == 0xff && b[i + 1] != 0x00 && !(b[i + 1] >= 0xd0 && b[i + 1] <= 0xd7))) ++i;
    }
  }
  return "truncated JPEG: the file ends before the end-of-image marker";
}

void appendToString(void* context, void* data, int size) {
  static_cast<std::string*>(context)->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
}

void checkImage8(const Image8& image, const std::string& path) {
  BV_CHECK_MSG(image.width > 0 && image.height > 0, path);
  BV_CHECK_EQ(image.pixels.size(), static_cast<std::size_t>(image.width) * image.height * image.channels);
}

}  // namespace

Image8 readImage(const std::string& path) {
  if (!fileExists(path)) throw InputError("image file does not exist", {path});
  const std::string bytes = readFile(path);
  if (bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0xff &&
      static_cast<unsigned char>(bytes[1]) == 0xd8) {
    const std::string problem = jpegStructureProblem(bytes);
    if (!problem.empty()) throw InputError(problem, {path});
  }
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw InputError("image file too large", {path});
  int w = 0, h = 0, c = 0;
  std::unique_ptr<unsigned char, StbFree> data(stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(bytes.data()),
                                                                     static_cast<int>(bytes.size()), &w, &h, &c, 0));
  if (!data)
    throw InputError(std::string("cannot decode image: ") + stbi_failure_reason(), {path, "", "a JPEG or PNG image"});
  Image8 image;
  image.width = w;
  image.height = h;
  image.channels = c;
  image.pixels.assign(data.get(), data.get() + static_cast<std::size_t>(w) * h * c);
  return image;
}

void writePng(const std::string& path, const Image8& image) {
  checkImage8(image, path);
  BV_CHECK_MSG(image.channels == 1 || image.channels == 3 || image.channels == 4, path);
  std::string bytes;
  if (!stbi_write_png_to_func(appendToString, &bytes, image.width, image.height, image.channels, image.pixels.data(),
                              image.width * image.channels))
    throw IoError("cannot encode PNG", {path});
  writeFileAtomic(path, bytes);
}

void writeJpeg(const std::string& path, const Image8& image, int quality) {
  checkImage8(image, path);
  BV_CHECK_MSG(image.channels == 1 || image.channels == 3, path);
  BV_CHECK(quality >= 1 && quality <= 100);
  std::string bytes;
  if (!stbi_write_jpg_to_func(appendToString, &bytes, image.width, image.height, image.channels, image.pixels.data(),
                              quality))
    throw IoError("cannot encode JPEG", {path});
  writeFileAtomic(path, bytes);
}

ImageF readExrDepth(const std::string& path) {
  if (!fileExists(path)) throw InputError("depth file does not exist", {path, "", "an OpenEXR depth image"});
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i data = header.dataWindow();
    const Imath::Box2i display = header.displayWindow();
    if (data.min != display.min)
      throw InputError("the data window does not start at the display window's origin",
                       {path, "", "an OpenEXR depth image"});
    const Imf::ChannelList& channels = header.channels();
    std::string name;
    if (channels.findChannel("Z")) {
      name = "Z";
    } else {
      int count = 0;
      for (auto it = channels.begin(); it != channels.end(); ++it, ++count) name = it.name();
      if (count != 1)
        throw InputError("the EXR holds " + std::to_string(count) + " channels and none named Z",
                         {path, "channels", "a channel Z or a single channel"});
    }
    if (!file.isComplete()) throw InputError("truncated EXR: pixel data is missing", {path});
    ImageF image;
    image.width = data.max.x - data.min.x + 1;
    image.height = data.max.y - data.min.y + 1;
    if (image.width <= 0 || image.height <= 0) throw InputError("empty EXR data window", {path});
    image.pixels.assign(static_cast<std::size_t>(image.width) * image.height, 0.0f);
    Imf::FrameBuffer frame;
    // OpenEXR addresses the slice with absolute pixel coordinates: shift the base by the origin.
    char* base = reinterpret_cast<char*>(image.pixels.data()) -
                 (static_cast<std::ptrdiff_t>(data.min.x) + static_cast<std::ptrdiff_t>(data.min.y) * image.width) *
                     static_cast<std::ptrdiff_t>(sizeof(float));
    frame.insert(name, Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * image.width));
    file.setFrameBuffer(frame);
    file.readPixels(data.min.y, data.max.y);
    return image;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(std::string("cannot read EXR: ") + e.what(), {path, "", "an OpenEXR depth image"});
  }
}

void writeExrDepth(const std::string& path, const ImageF& depth) {
  BV_CHECK_MSG(depth.width > 0 && depth.height > 0, path);
  BV_CHECK_EQ(depth.pixels.size(), static_cast<std::size_t>(depth.width) * depth.height);
  AtomicFile target(path);
  try {
    Imf::Header header(depth.width, depth.height);
    header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
    header.compression() = Imf::ZIP_COMPRESSION;
    Imf::OutputFile file(target.tempPath().c_str(), header);
    Imf::FrameBuffer frame;
    frame.insert("Z", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(depth.pixels.data())),
                                 sizeof(float), sizeof(float) * depth.width));
    file.setFrameBuffer(frame);
    file.writePixels(depth.height);
  } catch (const std::exception& e) {
    throw IoError(std::string("cannot write EXR: ") + e.what(), {path});
  }
  target.commit();
}

}  // namespace bv::io
