#include "bv/scenes/scene.h"

#include <algorithm>
#include <cctype>

#include "bv/core/check.h"
#include "bv/core/error.h"

namespace bv::scenes {
namespace {

constexpr std::array<const char*, static_cast<std::size_t>(Label::kCount)> kLabelNames = {
    "other", "wall",    "floor",  "ceiling", "door",    "window", "desk",      "chair",
    "shelf", "cabinet", "pillar", "couch",   "monitor", "plant",  "whiteboard"};

}  // namespace

const char* labelName(Label label) {
  const auto i = static_cast<std::size_t>(label);
  BV_CHECK_LT(i, kLabelNames.size());
  return kLabelNames[i];
}

Label labelFromName(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  for (std::size_t i = 0; i < kLabelNames.size(); ++i)
    if (lower == kLabelNames[i]) return static_cast<Label>(i);
  std::string known;
  for (const char* n : kLabelNames) known += (known.empty() ? "" : ", ") + std::string(n);
  throw InputError("unknown label '" + name + "'", {"", "label", "one of: " + known});
}

Vec3 Scene::normal(std::size_t t) const {
  const Triangle& tri = triangles[t];
  const Vec3 a = vertex(tri[0]), b = vertex(tri[1]), c = vertex(tri[2]);
  return (b - a).cross(c - a).normalized();
}

double Scene::area(std::size_t t) const {
  const Triangle& tri = triangles[t];
  const Vec3 a = vertex(tri[0]), b = vertex(tri[1]), c = vertex(tri[2]);
  return 0.5 * (b - a).cross(c - a).norm();
}

Bounds3 Scene::bounds() const {
  Bounds3 b;
  for (const Vertex& v : vertices) b.extend(Vec3(v.x, v.y, v.z));
  return b;
}

std::uint16_t Scene::addMaterial(const Material& material) {
  for (std::size_t i = 0; i < materials.size(); ++i)
    if (materials[i].name == material.name) return static_cast<std::uint16_t>(i);
  BV_CHECK_LT(materials.size(), 65535u);
  materials.push_back(material);
  return static_cast<std::uint16_t>(materials.size() - 1);
}

void Scene::addTriangle(const Vec3& a, const Vec3& b, const Vec3& c, std::uint16_t material, Label label,
                        std::uint32_t object) {
  const auto base = static_cast<std::uint32_t>(vertices.size());
  for (const Vec3* p : {&a, &b, &c})
    vertices.push_back({static_cast<float>(p->x()), static_cast<float>(p->y()), static_cast<float>(p->z()), 0.0f});
  triangles.push_back({base, base + 1, base + 2});
  triangleMaterial.push_back(material);
  triangleLabel.push_back(label);
  triangleObject.push_back(object);
}

void Scene::addQuad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, std::uint16_t material, Label label,
                    std::uint32_t object) {
  const auto base = static_cast<std::uint32_t>(vertices.size());
  for (const Vec3* p : {&a, &b, &c, &d})
    vertices.push_back({static_cast<float>(p->x()), static_cast<float>(p->y()), static_cast<float>(p->z()), 0.0f});
  triangles.push_back({base, base + 1, base + 2});
  triangles.push_back({base, base + 2, base + 3});
  for (int i = 0; i < 2; ++i) {
    triangleMaterial.push_back(material);
    triangleLabel.push_back(label);
    triangleObject.push_back(object);
  }
}

void Scene::append(const Scene& other) {
  std::vector<std::uint16_t> remap(other.materials.size());
  for (std::size_t i = 0; i < other.materials.size(); ++i) remap[i] = addMaterial(other.materials[i]);
  const auto base = static_cast<std::uint32_t>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (std::size_t t = 0; t < other.triangles.size(); ++t) {
    const Triangle& tri = other.triangles[t];
    triangles.push_back({tri[0] + base, tri[1] + base, tri[2] + base});
    triangleMaterial.push_back(remap[other.triangleMaterial[t]]);
    triangleLabel.push_back(other.triangleLabel[t]);
    triangleObject.push_back(other.triangleObject[t]);
  }
}

void Scene::checkConsistent() const {
  BV_CHECK_EQ(triangleMaterial.size(), triangles.size());
  BV_CHECK_EQ(triangleLabel.size(), triangles.size());
  BV_CHECK_EQ(triangleObject.size(), triangles.size());
  for (const Triangle& tri : triangles)
    for (std::uint32_t i : tri) BV_CHECK_LT(i, vertices.size());
  for (std::uint16_t m : triangleMaterial) BV_CHECK_LT(m, materials.size());
}

void addBox(Scene& scene, const Vec3& lo, const Vec3& hi, std::uint16_t material, Label label, bool inwards,
            std::uint32_t object) {
  // Corners p[i] with bit 0 -> x, bit 1 -> y, bit 2 -> z.
  std::array<Vec3, 8> p;
  for (int i = 0; i < 8; ++i) p[i] = Vec3(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  // Each face listed counter-clockwise seen from outside.
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (int f = 0; f < 6; ++f) {
    const int* q = faces[f];
    Label faceLabel = label;
    if (label == Label::Wall && inwards) faceLabel = f == 0 ? Label::Floor : f == 1 ? Label::Ceiling : Label::Wall;
    if (inwards)
      scene.addQuad(p[q[0]], p[q[3]], p[q[2]], p[q[1]], material, faceLabel, object);
    else
      scene.addQuad(p[q[0]], p[q[1]], p[q[2]], p[q[3]], material, faceLabel, object);
  }
}

Scene makeShoebox(const Vec3& size, const Material& material) {
  Scene scene;
  scene.name = "shoebox";
  const std::uint16_t m = scene.addMaterial(material);
  addBox(scene, Vec3::Zero(), size, m, Label::Wall, /*inwards=*/true);
  return scene;
}

Scene makePlate(const Vec3& centre, const Vec3& normal, double side, const Material& material) {
  Scene scene;
  scene.name = "plate";
  const std::uint16_t m = scene.addMaterial(material);
  const Vec3 n = normal.normalized();
  const Vec3 helper = std::abs(n.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
  const Vec3 u = helper.cross(n).normalized() * (0.5 * side);
  const Vec3 v = n.cross(u).normalized() * (0.5 * side);
  scene.addQuad(centre - u - v, centre + u - v, centre + u + v, centre - u + v, m, Label::Wall);
  return scene;
}

}  // namespace bv::scenes
