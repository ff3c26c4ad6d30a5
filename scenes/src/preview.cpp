#include "bv/scenes/preview.h"

#include <stb_image_write.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/plot.h"

namespace bv::scenes {
namespace {

using Rgb = std::array<unsigned char, 3>;

Rgb labelColour(Label l) {
  switch (l) {
    case Label::Desk:
      return {196, 150, 90};
    case Label::Chair:
      return {70, 110, 170};
    case Label::Shelf:
      return {140, 90, 50};
    case Label::Cabinet:
      return {150, 150, 160};
    case Label::Pillar:
      return {90, 90, 90};
    case Label::Couch:
      return {120, 70, 140};
    case Label::Monitor:
      return {30, 30, 30};
    case Label::Plant:
      return {60, 150, 60};
    case Label::Whiteboard:
      return {235, 235, 250};
    case Label::Door:
      return {150, 90, 40};
    case Label::Window:
      return {60, 140, 230};
    default:
      return {180, 180, 180};
  }
}

struct Canvas {
  Image img;
  Vec2 origin;  // world xy of pixel (0, height)
  double scale;

  Vec2 toPixel(const Vec3& p) const {
    return {(p.x() - origin.x()) * scale, img.height - (p.y() - origin.y()) * scale};
  }
  void set(int x, int y, const Rgb& c) {
    if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
    std::copy(c.begin(), c.end(), img.rgb.begin() + 3 * (static_cast<std::size_t>(y) * img.width + x));
  }
  void triangle(const Vec2& a, const Vec2& b, const Vec2& c, const Rgb& colour) {
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(img.width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(img.height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    auto edge = [](const Vec2& p, const Vec2& q, const Vec2& r) {
      return (q.x() - p.x()) * (r.y() - p.y()) - (q.y() - p.y()) * (r.x() - p.x());
    };
    const double area = edge(a, b, c);
    if (std::abs(area) < 1e-12) return;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Vec2 p(x + 0.5, y + 0.5);
        const double w0 = edge(b, c, p) / area, w1 = edge(c, a, p) / area, w2 = edge(a, b, p) / area;
        if (w0 >= 0 && w1 >= 0 && w2 >= 0) set(x, y, colour);
      }
  }
  void line(const Vec2& a, const Vec2& b, const Rgb& colour, int thickness) {
    const double len = (b - a).norm();
    const int steps = std::max(1, static_cast<int>(std::ceil(len * 2)));
    for (int i = 0; i <= steps; ++i) {
      const Vec2 p = a + (b - a) * (static_cast<double>(i) / steps);
      for (int dy = -thickness / 2; dy <= thickness / 2; ++dy)
        for (int dx = -thickness / 2; dx <= thickness / 2; ++dx)
          set(static_cast<int>(p.x()) + dx, static_cast<int>(p.y()) + dy, colour);
    }
  }
  void disc(const Vec2& c, double r, const Rgb& colour) {
    for (int y = static_cast<int>(c.y() - r); y <= static_cast<int>(c.y() + r) + 1; ++y)
      for (int x = static_cast<int>(c.x() - r); x <= static_cast<int>(c.x() + r) + 1; ++x) {
        const double d = std::hypot(x + 0.5 - c.x(), y + 0.5 - c.y());
        if (d <= r && d >= r - 1.5) set(x, y, colour);
      }
  }
};

}  // namespace

Image renderPlan(const Scene& scene, const std::vector<RigPose>& poses, const PreviewOptions& options) {
  Bounds3 b = scene.bounds();
  for (const RigPose& p : poses) b.extend(p.headWorld);
  if (b.empty()) b.extend(Vec3::Zero());
  const double margin = 0.5;
  const Vec2 lo(b.lo.x() - margin, b.lo.y() - margin), hi(b.hi.x() + margin, b.hi.y() + margin);
  const Vec2 ext = hi - lo;
  const double scale = std::min(options.pixelsPerMetre, options.maxPixels / std::max(ext.x(), ext.y()));
  Canvas cv;
  cv.scale = scale;
  cv.origin = lo;
  cv.img.width = std::max(1, static_cast<int>(std::ceil(ext.x() * scale)));
  cv.img.height = std::max(1, static_cast<int>(std::ceil(ext.y() * scale)));
  cv.img.rgb.assign(static_cast<std::size_t>(cv.img.width) * cv.img.height * 3, 255);
  cv.img.originX = lo.x();
  cv.img.originY = lo.y();
  cv.img.metresPerPixel = 1.0 / scale;

  auto corners = [&](std::size_t t, Vec2* p, double* topZ) {
    double z = -1e300;
    for (int k = 0; k < 3; ++k) {
      const Vec3 v = scene.vertex(scene.triangles[t][k]);
      p[k] = cv.toPixel(v);
      z = std::max(z, v.z());
    }
    if (topZ) *topZ = z;
  };
  // Floors first, then upward faces of everything else from low to high, then walls.
  std::vector<std::pair<double, std::size_t>> tops;
  for (std::size_t t = 0; t < scene.triangleCount(); ++t) {
    const Label l = scene.triangleLabel[t];
    const double nz = scene.normal(t).z();
    Vec2 p[3];
    double z;
    corners(t, p, &z);
    if (l == Label::Floor && nz > 0.7)
      cv.triangle(p[0], p[1], p[2], {228, 228, 228});
    else if (l != Label::Ceiling && l != Label::Wall && l != Label::Floor && nz > 0.7)
      tops.push_back({z, t});
  }
  std::sort(tops.begin(), tops.end());
  for (const auto& [z, t] : tops) {
    Vec2 p[3];
    corners(t, p, nullptr);
    cv.triangle(p[0], p[1], p[2], labelColour(scene.triangleLabel[t]));
  }
  for (std::size_t t = 0; t < scene.triangleCount(); ++t) {
    const Label l = scene.triangleLabel[t];
    if ((l != Label::Wall && l != Label::Window && l != Label::Door) || std::abs(scene.normal(t).z()) > 0.3) continue;
    Vec2 p[3];
    corners(t, p, nullptr);
    const Rgb c = l == Label::Wall ? Rgb{0, 0, 0} : labelColour(l);
    const int th = l == Label::Wall ? 2 : 4;
    for (int k = 0; k < 3; ++k) cv.line(p[k], p[(k + 1) % 3], c, th);
  }
  for (const RigPose& pose : poses) {
    const Vec2 c = cv.toPixel(pose.headWorld);
    const Vec3 tipW = pose.headWorld + 0.6 * Vec3(std::cos(pose.yawRadians), std::sin(pose.yawRadians), 0);
    const Vec2 tip = cv.toPixel(tipW);
    cv.disc(c, options.poseRadiusM * scale, {220, 30, 30});
    cv.line(c, tip, {220, 30, 30}, 2);
    for (double s : {-1.0, 1.0}) {
      const double a = pose.yawRadians + kPi - s * 0.45;
      const Vec3 wing = tipW + 0.2 * Vec3(std::cos(a), std::sin(a), 0);
      cv.line(tip, cv.toPixel(wing), {220, 30, 30}, 2);
    }
  }
  return cv.img;
}

void writePng(const Image& image, const std::string& path) {
  std::string bytes;
  auto sink = [](void* context, void* data, int size) {
    static_cast<std::string*>(context)->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
  };
  if (!stbi_write_png_to_func(sink, &bytes, image.width, image.height, 3, image.rgb.data(), image.width * 3))
    throw IoError("cannot encode PNG", {path});
  writeFileAtomic(path, bytes);
}

void writePlanPng(const Image& plan, const std::string& title, const std::string& path) {
  const double m = plan.metresPerPixel > 0 ? plan.metresPerPixel : 1.0;
  const double wM = plan.width * m, hM = plan.height * m;
  // The figure keeps the plan's aspect; the longer side about 1000 pixels.
  const double aspect = hM / std::max(wM, 1e-9);
  const int fw = aspect <= 1 ? 1100 : static_cast<int>(std::lround(900 / aspect)) + 200;
  const int fh = aspect <= 1 ? static_cast<int>(std::lround(900 * aspect)) + 160 : 1060;
  plot::Figure f(std::max(400, fw), std::max(300, fh));
  const std::string img = f.rgbArray(plan.rgb, plan.width, plan.height);
  f << "set title " + plot::quoted(title) + "\nset xlabel 'x, east (m)'\nset ylabel 'y, north (m)'\nset size ratio -1\n"
    << "set xrange [" + plot::number(plan.originX) + ":" + plot::number(plan.originX + wM) + "]\n"
    << "set yrange [" + plot::number(plan.originY) + ":" + plot::number(plan.originY + hM) +
           "]\nset grid front lc rgb '#b0b0b0'\n"
    << "plot " + img + " dx=" + plot::number(m) + " dy=" + plot::number(m) + " origin=(" +
           plot::number(plan.originX + m / 2) + "," + plot::number(plan.originY + m / 2) + ") with rgbimage notitle\n";
  f.writePng(path);
}

}  // namespace bv::scenes
