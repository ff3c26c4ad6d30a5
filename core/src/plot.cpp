#include "bv/core/plot.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>

#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::plot {

namespace fs = std::filesystem;

namespace {

std::atomic<unsigned> counter{0};

// A private work folder inside `base`, removed on destruction.
struct WorkDir {
  std::string path;
  explicit WorkDir(const std::string& base) {
    path = (fs::path(base.empty() ? "." : base) /
            (".plot-" + std::to_string(::getpid()) + "-" + std::to_string(counter++)))
               .string();
    makeDirectories(path);
  }
  ~WorkDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string replaceAll(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()))
    s.replace(p, from.size(), to);
  return s;
}

// matplotlib's viridis at 0, 1/8, ..., 1 (dark purple to yellow).
constexpr double kViridis[9][3] = {{68, 1, 84},    {71, 44, 122}, {59, 81, 139},  {44, 113, 142}, {33, 144, 141},
                                   {39, 173, 129}, {92, 200, 99}, {170, 220, 50}, {253, 231, 37}};

}  // namespace

std::array<std::uint8_t, 3> depthColour(double t) {
  // Near (t = 0) is viridis's bright end; linear between its anchors.
  const double v = (1.0 - std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0)) * 8.0;
  const int i = std::min(7, static_cast<int>(v));
  const double f = v - i;
  std::array<std::uint8_t, 3> c{};
  for (int k = 0; k < 3; ++k)
    c[k] = static_cast<std::uint8_t>(std::lround(kViridis[i][k] * (1 - f) + kViridis[i + 1][k] * f));
  return c;
}

std::string depthPalette() {
  std::string s = "set palette defined (";
  char entry[32];
  for (int k = 0; k <= 8; ++k) {
    const auto c = depthColour(k / 8.0);
    std::snprintf(entry, sizeof entry, "%s%d '#%02x%02x%02x'", k ? ", " : "", k, c[0], c[1], c[2]);
    s += entry;
  }
  return s + ")\n";
}

Figure::Figure(int widthPixels, int heightPixels) : width_(widthPixels), height_(heightPixels) {}

std::string Figure::floatArray(const std::vector<float>& values, int cols, int rows) {
  Blob b;
  b.name = "a" + std::to_string(blobs_.size()) + ".f32";
  b.bytes.resize(values.size() * sizeof(float));
  std::vector<float> clean(values);
  for (float& v : clean)
    if (!std::isfinite(v)) v = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(b.bytes.data(), clean.data(), b.bytes.size());
  blobs_.push_back(std::move(b));
  return "'@DIR@/" + blobs_.back().name + "' binary array=(" + std::to_string(cols) + "," + std::to_string(rows) +
         ") format='%float'";
}

std::string Figure::rgbArray(const std::vector<std::uint8_t>& rgb, int cols, int rows) {
  Blob b;
  b.name = "a" + std::to_string(blobs_.size()) + ".rgb";
  b.bytes.assign(rgb.begin(), rgb.end());
  blobs_.push_back(std::move(b));
  // flipy: the bytes start with the top row.
  return "'@DIR@/" + blobs_.back().name + "' binary array=(" + std::to_string(cols) + "," + std::to_string(rows) +
         ") format='%uchar' flipy";
}

Figure& Figure::operator<<(const std::string& text) {
  script_ += text;
  return *this;
}

void Figure::render(const std::string& terminal, const std::string& workBase, const std::string& extension,
                    const std::string& finalPath, std::string* text) const {
  const WorkDir work(workBase);
  for (const Blob& b : blobs_) writeFileAtomic(work.path + "/" + b.name, b.bytes);
  const std::string out = work.path + "/figure." + extension;
  const std::string gp = work.path + "/figure.gp";
  writeFileAtomic(gp, "set terminal " + terminal + " size " + std::to_string(width_) + "," + std::to_string(height_) +
                          " font 'DejaVu Sans,10' background '#ffffff'\nset output " + quoted(out) + "\n" +
                          replaceAll(script_, "@DIR@", work.path) + "\nunset output\n");
  const std::string err = work.path + "/figure.err";
  const std::string cmd = "gnuplot " + quoted(gp) + " 2> " + quoted(err);
  const int rc = std::system(cmd.c_str());
  if (rc != 0 || !fileExists(out)) {
    std::string message = fileExists(err) ? readFile(err) : std::string();
    while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
    if (message.empty()) message = "gnuplot did not run (apt-get install gnuplot-nox)";
    throw IoError("gnuplot failed: " + message, {finalPath.empty() ? std::string("<figure>") : finalPath});
  }
  if (text) {
    *text = readFile(out);
    return;
  }
  // The same folder as the target, so the rename is atomic.
  std::error_code ec;
  fs::rename(out, finalPath, ec);
  if (ec) throw IoError("cannot write the picture: " + ec.message(), {finalPath});
}

void Figure::writePng(const std::string& path) const {
  const fs::path target(path);
  render("pngcairo", target.parent_path().string(), "png", path, nullptr);
}

std::string Figure::svg(const std::string& workDir) const {
  std::string text;
  render("svg dynamic", workDir, "svg", "", &text);
  const auto start = text.find("<svg");
  return start == std::string::npos ? text : text.substr(start);
}

std::string number(double v) {
  if (!std::isfinite(v)) return "NaN";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string quoted(const std::string& text) {
  return "'" + replaceAll(text, "'", "''") + "'";
}

std::string dataBlock(const std::string& name, const std::vector<std::vector<double>>& rows) {
  std::string s = "$" + name + " << EOD\n";
  for (const auto& row : rows) {
    for (std::size_t i = 0; i < row.size(); ++i) s += (i ? " " : "") + number(row[i]);
    s += "\n";
  }
  return s + "EOD\n";
}

}  // namespace bv::plot
