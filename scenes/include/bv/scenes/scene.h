#pragma once
// The scene model: one triangle mesh with a material and a label per triangle, plus the material
// table. Everything the simulator and the camera need, laid out so that Embree can use the vertex
// and index buffers in place (no copies).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "bv/core/math.h"

namespace bv::scenes {

// Octave bands of every frequency-dependent quantity: 125 Hz ... 16 kHz.
constexpr int kNumBands = 8;
constexpr std::array<double, kNumBands> kBandCentresHz = {125, 250, 500, 1000, 2000, 4000, 8000, 16000};
using BandArray = std::array<float, kNumBands>;

// Acoustic and visual properties of a surface.
struct Material {
  std::string name;
  BandArray absorption{};    // energy absorption coefficient per band, [0, 1]
  BandArray scattering{};    // fraction of reflected energy scattered diffusely per band, [0, 1]
  BandArray transmission{};  // fraction of incident energy transmitted per band: 0 (opaque) in every band, the only
                             // value the readers and the renderer accept (transmission is not modelled)
  float albedo = 0.5f;       // grayscale diffuse reflectance for the camera, [0, 1]
  std::string source;        // where the values come from (citation)
};

// What a triangle belongs to; stored per triangle, used for previews, statistics and sensor models.
enum class Label : std::uint8_t {
  Other = 0,
  Wall,
  Floor,
  Ceiling,
  Door,
  Window,
  Desk,
  Chair,
  Shelf,
  Cabinet,
  Pillar,
  Couch,
  Monitor,
  Plant,
  Whiteboard,
  kCount
};
const char* labelName(Label label);
// Throws bv::InputError for an unknown name (case-insensitive).
Label labelFromName(const std::string& name);

// Vertices are stored with a 16-byte stride (x, y, z, unused) so that Embree can read them in
// place: it loads each vertex with a 16-byte SSE load, which a tightly packed float3 buffer would
// overrun at its last vertex.
struct Vertex {
  float x, y, z, unused;
};
using Triangle = std::array<std::uint32_t, 3>;

struct Scene {
  std::string name;
  std::vector<Vertex> vertices;     // #vertices, world frame, metres
  std::vector<Triangle> triangles;  // #triangles, indices into vertices, counter-clockwise seen from the front
  std::vector<std::uint16_t> triangleMaterial;  // #triangles, index into materials
  std::vector<Label> triangleLabel;             // #triangles
  std::vector<std::uint32_t> triangleObject;    // #triangles, object instance id (0: structure)
  std::vector<Material> materials;

  std::size_t triangleCount() const { return triangles.size(); }
  Vec3 vertex(std::uint32_t i) const { return Vec3(vertices[i].x, vertices[i].y, vertices[i].z); }
  // Unit normal of triangle t (right-hand rule over its vertex order).
  Vec3 normal(std::size_t t) const;
  double area(std::size_t t) const;
  Bounds3 bounds() const;

  // Adds a material, or returns the index of one with the same name.
  std::uint16_t addMaterial(const Material& material);
  // Appends a triangle with its attributes (vertices by position).
  void addTriangle(const Vec3& a, const Vec3& b, const Vec3& c, std::uint16_t material, Label label,
                   std::uint32_t object = 0);
  // A planar quad a-b-c-d as two triangles.
  void addQuad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, std::uint16_t material, Label label,
               std::uint32_t object = 0);
  // Appends all of `other` (its materials merged by name).
  void append(const Scene& other);

  // Throws bv::CheckFailure when the per-triangle arrays disagree in length or an index is out of
  // range (an internal invariant; imported meshes are validated by the importer with InputErrors).
  void checkConsistent() const;
};

// Primitives used by the generator, the shipped scenes and the tests.
// An axis-aligned box [lo, hi]; normals point inwards when `inwards` (a room) or outwards (furniture).
void addBox(Scene& scene, const Vec3& lo, const Vec3& hi, std::uint16_t material, Label label, bool inwards,
            std::uint32_t object = 0);
// A closed shoebox room [0, size] with one material; floor/ceiling/walls labelled; normals inwards.
Scene makeShoebox(const Vec3& size, const Material& material);
// A square plate of side `side` centred at `centre` with unit normal `normal` (one-sided triangles,
// front facing `normal`).
Scene makePlate(const Vec3& centre, const Vec3& normal, double side, const Material& material);

}  // namespace bv::scenes
