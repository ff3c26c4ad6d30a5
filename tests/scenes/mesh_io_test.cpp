#include "bv/scenes/mesh_io.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/scenes/generator.h"
#include "bv/scenes/load.h"

namespace bv::scenes {
namespace {

namespace fs = std::filesystem;

std::string tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("bv_scenes_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

void write(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

void expectSameScene(const Scene& a, const Scene& b) {
  ASSERT_EQ(a.triangleCount(), b.triangleCount());
  for (std::size_t t = 0; t < a.triangleCount(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Vertex& va = a.vertices[a.triangles[t][k]];
      const Vertex& vb = b.vertices[b.triangles[t][k]];
      ASSERT_EQ(va.x, vb.x) << "triangle " << t;
      ASSERT_EQ(va.y, vb.y) << "triangle " << t;
      ASSERT_EQ(va.z, vb.z) << "triangle " << t;
    }
    ASSERT_EQ(a.materials[a.triangleMaterial[t]].name, b.materials[b.triangleMaterial[t]].name);
    ASSERT_EQ(a.triangleLabel[t], b.triangleLabel[t]);
    ASSERT_EQ(a.triangleObject[t], b.triangleObject[t]);
  }
  ASSERT_EQ(a.materials.size(), b.materials.size());
  for (std::size_t m = 0; m < a.materials.size(); ++m) {
    EXPECT_EQ(a.materials[m].name, b.materials[m].name);
    EXPECT_EQ(a.materials[m].absorption, b.materials[m].absorption);
    EXPECT_EQ(a.materials[m].scattering, b.materials[m].scattering);
    EXPECT_EQ(a.materials[m].transmission, b.materials[m].transmission);
    EXPECT_EQ(a.materials[m].albedo, b.materials[m].albedo);
  }
}

TEST(MeshIo, GeneratedSceneRoundTripsThroughGlbGltfAndObj) {
  const std::string dir = tempDir("roundtrip");
  OfficeParams p;
  p.preset = "mixed";
  const Scene scene = generateOffice(p, 4);
  for (const char* ext : {".glb", ".gltf", ".obj"}) {
    SCOPED_TRACE(ext);
    const std::string path = dir + "/office" + ext;
    exportScene(scene, path);
    ASSERT_TRUE(fileExists(path));
    ASSERT_TRUE(fileExists(sidecarPath(path)));
    ImportReport report;
    const Scene back = importMesh(path, {}, &report);
    EXPECT_TRUE(report.usedSidecar);
    EXPECT_EQ(report.degenerateDropped, 0u);
    expectSameScene(scene, back);
  }
  EXPECT_TRUE(fileExists(dir + "/office.mtl"));
  // Same seed: byte-identical mesh and sidecar files.
  const std::string again = dir + "/again.glb";
  exportScene(generateOffice(p, 4), again);
  EXPECT_EQ(readFile(again), readFile(dir + "/office.glb"));
  std::string s1 = readFile(sidecarPath(again)), s2 = readFile(sidecarPath(dir + "/office.glb"));
  s1.replace(s1.find("again.glb"), 9, "office.glb");
  EXPECT_EQ(s1, s2);
  fs::remove_all(dir);
}

// Without the sidecar the materials come back through the name rules: library names are kept
// (our exports name materials after the library, '#<room>' for jittered copies) and the labels
// through the object names.
TEST(MeshIo, WithoutSidecarMaterialsMapByName) {
  const std::string dir = tempDir("nosidecar");
  OfficeParams p;
  p.preset = "office";
  const Scene scene = generateOffice(p, 2);
  const std::string path = dir + "/office.glb";
  exportScene(scene, path);
  fs::remove(sidecarPath(path));
  const Scene back = importMesh(path);
  ASSERT_EQ(back.triangleCount(), scene.triangleCount());
  for (std::size_t t = 0; t < scene.triangleCount(); ++t) {
    EXPECT_EQ(baseMaterialName(scene.materials[scene.triangleMaterial[t]].name),
              back.materials[back.triangleMaterial[t]].name);
    EXPECT_EQ(scene.triangleLabel[t], back.triangleLabel[t]);
  }
  fs::remove_all(dir);
}

TEST(MeshIo, StaleSidecarIsAnError) {
  const std::string dir = tempDir("stale");
  OfficeParams p;
  exportScene(generateOffice(p, 1), dir + "/a.obj");
  exportScene(generateOffice(p, 2), dir + "/b.obj");
  fs::copy_file(dir + "/b.obj.scene.json", dir + "/a.obj.scene.json", fs::copy_options::overwrite_existing);
  try {
    importMesh(dir + "/a.obj");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("does not match the mesh"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("a.obj"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

std::string errorOf(const std::string& path, const ImportOptions& o = {}) {
  try {
    importMesh(path, o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(MeshIo, BadMeshesGetClearMessages) {
  const std::string dir = tempDir("bad");
  const std::string mtl = "newmtl wall_paint\n";
  write(dir + "/m.mtl", mtl);
  const std::string head = "mtllib m.mtl\nusemtl wall_paint\n";

  write(dir + "/empty.obj", head + "v 0 0 0\nv 1 0 0\n");
  // Vertices but no faces. (Assimp gives such a file its "DefaultMaterial", which no mapping rule
  // matches: the default material lets the import reach the emptiness check.)
  ImportOptions anyMaterial;
  anyMaterial.defaultMaterial = "painted_plasterboard";
  const std::string empty = errorOf(dir + "/empty.obj", anyMaterial);
  EXPECT_NE(empty.find("empty.obj"), std::string::npos) << empty;
  EXPECT_NE(empty.find("mesh is empty"), std::string::npos) << empty;
  // Without a default material too: a mesh with no faces never reaches the material mapping.
  const std::string emptyNoDefault = errorOf(dir + "/empty.obj");
  EXPECT_NE(emptyNoDefault.find("mesh is empty"), std::string::npos) << emptyNoDefault;
  // A default material the library lacks names the mesh and the option.
  ImportOptions unknownDefault;
  unknownDefault.defaultMaterial = "concrete";
  const std::string badDefault = errorOf(dir + "/empty.obj", unknownDefault);
  EXPECT_NE(badDefault.find("empty.obj: default material: unknown material 'concrete'"), std::string::npos)
      << badDefault;

  write(dir + "/nan.obj", head + "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n");
  const std::string nan = errorOf(dir + "/nan.obj");
  EXPECT_NE(nan.find("nan.obj"), std::string::npos) << nan;
  EXPECT_NE(nan.find("not finite"), std::string::npos) << nan;

  write(dir + "/index.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  const std::string index = errorOf(dir + "/index.ply", [] {
    ImportOptions o;
    o.defaultMaterial = "painted_plasterboard";
    return o;
  }());
  EXPECT_NE(index.find("index.ply"), std::string::npos) << index;
  // The file name holds "index" too: look for the message's own words.
  EXPECT_NE(index.find("vertex index 7 out of range"), std::string::npos) << index;

  // One degenerate triangle (a repeated point) is dropped and counted, the good one kept.
  write(dir + "/degenerate.obj", head + "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\n");
  ImportReport rep;
  const Scene s = importMesh(dir + "/degenerate.obj", {}, &rep);
  EXPECT_EQ(s.triangleCount(), 1u);
  EXPECT_EQ(rep.degenerateDropped, 1u);
  EXPECT_EQ(s.materials[s.triangleMaterial[0]].name, "painted_plasterboard");
  EXPECT_EQ(s.triangleLabel[0], Label::Wall);

  write(dir + "/onlydegenerate.obj", head + "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  EXPECT_NE(errorOf(dir + "/onlydegenerate.obj").find("degenerate"), std::string::npos);

  write(dir + "/huge.obj", head + "v 0 0 0\nv 5000 0 0\nv 0 5000 0\nf 1 2 3\n");
  const std::string huge = errorOf(dir + "/huge.obj");
  EXPECT_NE(huge.find("implausible"), std::string::npos) << huge;
  EXPECT_NE(huge.find("huge.obj"), std::string::npos) << huge;
  ImportOptions mm;
  mm.unitScale = 0.001;
  EXPECT_EQ(importMesh(dir + "/huge.obj", mm).triangleCount(), 1u);

  write(dir + "/m2.mtl", "newmtl zebra_stripes\n");
  write(dir + "/unmapped.obj", "mtllib m2.mtl\no thing\nusemtl zebra_stripes\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const std::string unmapped = errorOf(dir + "/unmapped.obj");
  EXPECT_NE(unmapped.find("zebra_stripes"), std::string::npos) << unmapped;
  EXPECT_NE(unmapped.find("unmapped.obj"), std::string::npos) << unmapped;
  ImportOptions withDefault;
  withDefault.defaultMaterial = "concrete_wall";
  ImportReport rd;
  const Scene d = importMesh(dir + "/unmapped.obj", withDefault, &rd);
  EXPECT_EQ(rd.defaultedTriangles, 1u);
  EXPECT_EQ(d.materials[0].name, "concrete_wall");

  write(dir + "/garbage.fbx", "this is not an fbx file");
  EXPECT_NE(errorOf(dir + "/garbage.fbx").find("cannot read mesh"), std::string::npos);
  fs::remove_all(dir);
}

TEST(MeshIo, ImportsStlAndPlyWithUpAxisAndScale) {
  const std::string dir = tempDir("stl");
  write(dir + "/tri.stl",
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 100 0 0\nvertex 0 0 "
        "100\nendloop\nendfacet\nendsolid t\n");
  ImportOptions o;
  o.unitScale = 0.01;
  o.upAxis = UpAxis::Y;
  o.defaultMaterial = "concrete_wall";
  const Scene s = importMesh(dir + "/tri.stl", o);
  ASSERT_EQ(s.triangleCount(), 1u);
  // File y up: (0, 0, 100) cm is 1 m along world -y.
  const Bounds3 b = s.bounds();
  EXPECT_FLOAT_EQ(b.lo.y(), -1.0f);
  EXPECT_FLOAT_EQ(b.hi.x(), 1.0f);
  EXPECT_FLOAT_EQ(b.hi.z(), 0.0f);
  // The same triangle as an ASCII PLY, in millimetres, z up: 1 m along world x and z.
  write(dir + "/tri.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1000 0 0\n0 0 1000\n3 0 1 2\n");
  o.unitScale = 0.001;
  o.upAxis = UpAxis::Z;
  const Scene p = importMesh(dir + "/tri.ply", o);
  ASSERT_EQ(p.triangleCount(), 1u);
  const Bounds3 pb = p.bounds();
  EXPECT_FLOAT_EQ(pb.hi.x(), 1.0f);
  EXPECT_FLOAT_EQ(pb.hi.z(), 1.0f);
  EXPECT_FLOAT_EQ(pb.lo.y(), 0.0f);
  EXPECT_FLOAT_EQ(pb.hi.y(), 0.0f);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace bv::scenes

namespace bv::scenes {
namespace {

// A sidecar whose material lets a reflection gain energy (absorption < 0) or has an albedo above 1
// is one ConfigError naming the sidecar and the key.
TEST(MeshIo, SidecarMaterialValuesOutOfRangeAreRefused) {
  const std::string dir = tempDir("badsidecar");
  const Scene scene = generateOffice(OfficeParams{}, 2);
  const std::string path = dir + "/office.glb";
  exportScene(scene, path);
  const std::string sidecar = readFile(sidecarPath(path));
  // A transmission is refused too: the renderer does not model sound through surfaces.
  for (const auto& [key, value] :
       {std::pair<std::string, std::string>{"absorption", "-0.5"}, {"albedo", "7"}, {"transmission", "0.3"}}) {
    // The first number after the key (inside its array for the bands) becomes `value`.
    std::string bad = sidecar;
    auto at = bad.find("\"" + key + "\":");
    ASSERT_NE(at, std::string::npos) << key;
    at = bad.find_first_of("-0123456789", at);
    bad.replace(at, bad.find_first_of(",]}", at) - at, value);
    writeFileAtomic(sidecarPath(path), bad);
    try {
      importMesh(path, {}, nullptr);
      ADD_FAILURE() << "no error for " << key << " " << value;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}

// A bare preset name is the preset.
TEST(MeshIo, BufferUrisOutsideTheMeshFolderAreRefused) {
  // A glTF whose buffer lies outside its folder ("../", or an absolute path) is refused, naming the
  // URI; the same mesh with the buffer beside it imports.
  const std::string dir = tempDir("uri");
  fs::create_directories(dir + "/model");
  // One triangle: 3 float3 positions (36 bytes), base64-free external buffer.
  std::string bin(36, '\0');
  const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::memcpy(bin.data(), v, sizeof v);
  write(dir + "/outside.bin", bin);
  write(dir + "/model/inside.bin", bin);
  auto gltf = [](const std::string& uri) {
    return std::string(R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "scene": 0,
      "nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}],
      "bufferViews": [{"buffer": 0, "byteLength": 36}], "buffers": [{"uri": ")") +
           uri + R"(", "byteLength": 36}]})";
  };
  ImportOptions o;
  o.defaultMaterial = "painted_plasterboard";
  o.minExtentM = 0.01;
  write(dir + "/model/m.gltf", gltf("../outside.bin"));
  const std::string message = errorOf(dir + "/model/m.gltf", o);
  EXPECT_NE(message.find("outside the mesh's folder"), std::string::npos) << message;
  EXPECT_NE(message.find("outside.bin"), std::string::npos) << message;
  // assimp joins an absolute URI to the mesh's folder: it names a file that does not exist there,
  // and the one outside is not read either.
  write(dir + "/model/m.gltf", gltf(dir + "/outside.bin"));
  const std::string absolute = errorOf(dir + "/model/m.gltf", o);
  EXPECT_NE(absolute.find("outside.bin"), std::string::npos) << absolute;
  write(dir + "/model/m.gltf", gltf("inside.bin"));
  EXPECT_EQ(importMesh(dir + "/model/m.gltf", o).triangleCount(), 1u);
}

// A glTF of one triangle at the end of a chain of `depth` nodes (the last one's child is `cycleTo`
// when given), as a .gltf and as a .glb.
std::string chainGltf(std::size_t depth, long cycleTo = -1) {
  std::string nodes;
  for (std::size_t i = 0; i + 1 < depth; ++i) nodes += "{\"children\": [" + std::to_string(i + 1) + "]},";
  nodes += cycleTo >= 0 ? "{\"mesh\": 0, \"children\": [" + std::to_string(cycleTo) + "]}" : "{\"mesh\": 0}";
  return R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "scene": 0, "nodes": [)" + nodes +
         R"(], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}],
      "bufferViews": [{"buffer": 0, "byteLength": 36}],
      "buffers": [{"uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA", "byteLength": 36}]})";
}

// The same as a glb: the buffer moves from the data URI into the binary chunk.
std::string glbOf(std::string json) {
  const std::string uri =
      R"("uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA", )";
  json.erase(json.find(uri), uri.size());
  while (json.size() % 4) json += ' ';
  std::string bin(36, '\0');
  const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::memcpy(bin.data(), v, sizeof v);
  auto u32 = [](std::uint32_t x) { return std::string(reinterpret_cast<const char*>(&x), 4); };
  const auto total = static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size());
  return "glTF" + u32(2) + u32(total) + u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json +
         u32(static_cast<std::uint32_t>(bin.size())) + "BIN" + std::string(1, '\0') + bin;
}

TEST(MeshIo, DeepOrCyclicNodeHierarchiesAreRefusedNotACrash) {
  // assimp imports (and frees) the hierarchy recursively: 100,000 nested nodes overflowed the
  // stack. Now a clear error; a 200-deep chain still imports.
  const std::string dir = tempDir("deep");
  ImportOptions o;
  o.defaultMaterial = "painted_plasterboard";
  o.minExtentM = 0.01;
  for (const std::string ext : {".gltf", ".glb"}) {
    auto file = [&](const std::string& stem, const std::string& json) {
      const std::string path = dir + "/" + stem + ext;
      write(path, ext == ".glb" ? glbOf(json) : json);
      return path;
    };
    EXPECT_EQ(importMesh(file("chain200", chainGltf(200)), o).triangleCount(), 1u) << ext;
    const std::string deep = errorOf(file("chain100k", chainGltf(100000)), o);
    EXPECT_NE(deep.find("more than 1000 levels deep"), std::string::npos) << deep;
    EXPECT_NE(deep.find("chain100k" + ext), std::string::npos) << deep;
    const std::string cycle = errorOf(file("cycle", chainGltf(5, 2)), o);
    EXPECT_NE(cycle.find("cycle"), std::string::npos) << cycle;
    const std::string selfParent = errorOf(file("self", chainGltf(1, 0)), o);
    EXPECT_NE(selfParent.find("cycle"), std::string::npos) << selfParent;
    const std::string badChild = errorOf(file("badchild", chainGltf(3, 7)), o);
    EXPECT_NE(badChild.find("not a node"), std::string::npos) << badChild;
  }
  std::string cut = glbOf(chainGltf(3));
  cut.resize(cut.size() - 60);  // into the JSON chunk
  write(dir + "/cut.glb", cut);
  const std::string truncated = errorOf(dir + "/cut.glb", o);
  EXPECT_NE(truncated.find("truncated"), std::string::npos) << truncated;
}

// From memory: each format gives the scene its file gives (the name rules, no sidecar); a mesh that
// names another file is refused naming it; the hierarchy guard holds; an unknown format is refused.
TEST(MeshIo, BytesImportAsTheirFileAndReferToNoOtherFile) {
  const std::string dir = tempDir("bytes");
  OfficeParams p;
  p.preset = "office";
  p.rooms = 2;
  const Scene scene = generateOffice(p, 3);
  ImportOptions o;
  o.useSidecar = false;
  for (const char* ext : {".glb", ".gltf", ".obj"}) {
    SCOPED_TRACE(ext);
    const std::string path = dir + "/office" + ext;
    exportScene(scene, path);
    if (std::string(ext) == ".gltf") {
      // The exported .gltf keeps its buffer in office.bin: refused from memory, naming it.
      try {
        (void)importMeshBytes(readFile(path), "office.gltf", o);
        ADD_FAILURE() << "a .gltf naming an external buffer was read from memory";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("office.bin: a mesh read from memory cannot refer to other files"),
                  std::string::npos)
            << e.what();
      }
      continue;
    }
    if (std::string(ext) == ".obj") {
      try {
        (void)importMeshBytes(readFile(path), "office.obj", o);
        ADD_FAILURE() << "an .obj naming its .mtl was read from memory";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("mtllib office.mtl): a mesh read from memory cannot refer"),
                  std::string::npos)
            << e.what();
      }
      std::string text = readFile(path);
      const auto at = text.find("mtllib");
      text.erase(at, text.find('\n', at) - at);  // the same mesh without its material file
      write(dir + "/plain.obj", text);
      expectSameScene(importMesh(dir + "/plain.obj", o), importMeshBytes(text, "plain.obj", o));
      continue;
    }
    expectSameScene(importMesh(path, o), importMeshBytes(readFile(path), "office.glb", o));
  }
  ImportOptions tiny = o;
  tiny.defaultMaterial = "painted_plasterboard";
  tiny.minExtentM = 0.01;
  try {
    (void)importMeshBytes(glbOf(chainGltf(100000)), "deep.glb", tiny);
    ADD_FAILURE() << "a 100 000-deep hierarchy was read from memory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("deep.glb: the node hierarchy is more than 1000 levels deep"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(importMeshBytes(chainGltf(200), "chain.gltf", tiny).triangleCount(), 1u);
  EXPECT_THROW((void)importMeshBytes("solid x\nendsolid x\n", "x.stl", o), InputError);
  EXPECT_THROW((void)importMeshBytes("", "x.obj", o), InputError);
  fs::remove_all(dir);
}

// A mesh is read by its extension's reader only: an OBJ's text named .gltf or .glb is refused, in
// a file and from memory, where assimp would otherwise fall back to the reader whose signature test
// passes and return the OBJ's triangle.
TEST(MeshIo, AMeshIsReadByItsExtensionsReaderOnly) {
  const std::string dir = tempDir("ext");
  const std::string obj = "o wall\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  ImportOptions o;
  o.useSidecar = false;
  o.defaultMaterial = "painted_plasterboard";
  o.minExtentM = 0.01;
  write(dir + "/wall.obj", obj);
  EXPECT_EQ(importMesh(dir + "/wall.obj", o).triangleCount(), 1u);
  EXPECT_EQ(importMeshBytes(obj, "wall.obj", o).triangleCount(), 1u);
  for (const char* ext : {".gltf", ".glb"}) {
    SCOPED_TRACE(ext);
    write(dir + "/wall" + ext, obj);
    const std::string message = errorOf(dir + "/wall" + ext, o);
    EXPECT_NE(message.find("wall" + std::string(ext)), std::string::npos) << message;
    EXPECT_THROW((void)importMeshBytes(obj, std::string("wall") + ext, o), InputError);
  }
  fs::remove_all(dir);
}

// A material library whose first statement is not newmtl crashed assimp 5.2.4 (a null material):
// refused naming the library and the line; one that starts with comments and newmtl reads.
TEST(MeshIo, AMaterialLibraryThatDoesNotStartWithNewmtlIsRefused) {
  const std::string dir = tempDir("mtl");
  write(dir + "/a.obj", "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl wall\nf 1 2 3\n");
  ImportOptions o;
  o.useSidecar = false;
  o.defaultMaterial = "painted_plasterboard";
  for (const char* bad : {"normals\n", "# c\n\n  map_Kd x.png\nnewmtl wall\n", "Kd 1 1 1\n"}) {
    write(dir + "/a.mtl", bad);
    const std::string message = errorOf(dir + "/a.obj", o);
    EXPECT_NE(message.find("a.mtl: line "), std::string::npos) << bad << ": " << message;
    EXPECT_NE(message.find("before any newmtl"), std::string::npos) << message;
  }
  write(dir + "/a.mtl", "# made by hand\n\nnewmtl wall\nKd 0.8 0.8 0.8\n");
  EXPECT_EQ(importMesh(dir + "/a.obj", o).triangleCount(), 1u);
  fs::remove_all(dir);
}

TEST(MeshIo, ExportLeavesNoPrivateDirectoryAndCleansAKilledOnesUp) {
  // A killed export leaves ".<name>.export-<pid>"; the next export to that target removes it once
  // its process is gone, and an export never leaves its own.
  const std::string dir = tempDir("export_leftovers");
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);  // a pid whose process is gone
  const std::string stale = dir + "/.m.glb.export-" + std::to_string(child);
  fs::create_directories(stale);
  write(stale + "/m.glb", "half");
  OfficeParams p;
  exportScene(generateOffice(p, 2), dir + "/m.glb");
  EXPECT_FALSE(fs::exists(stale));
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".export-"), std::string::npos) << e.path();
  EXPECT_TRUE(fs::exists(dir + "/m.glb"));
}

TEST(MeshIo, AFolderWhereTheSidecarGoesWritesNoMesh) {
  // The mesh was written, then its sidecar failed: now the folder is refused before anything is
  // written, and the sidecar is staged with the mesh so a failed write leaves neither.
  const std::string dir = tempDir("sidecar_folder");
  const Scene scene = generateOffice(OfficeParams{}, 2);
  for (const std::string ext : {".glb", ".gltf", ".obj"}) {
    const std::string mesh = dir + "/m" + ext;
    fs::create_directories(sidecarPath(mesh));
    try {
      exportScene(scene, mesh);
      FAIL() << "exported beside a folder named like its sidecar";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("is a folder"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(mesh)) << ext;
    fs::remove_all(sidecarPath(mesh));
    exportScene(scene, mesh);
    EXPECT_TRUE(fileExists(mesh) && fileExists(sidecarPath(mesh))) << ext;
  }
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".export-"), std::string::npos) << e.path();
}

TEST(LoadScene, BarePresetNameIsThePreset) {
  const Scene a = loadScene("office?seed=3"), b = loadScene("preset:office?seed=3");
  EXPECT_EQ(a.triangleCount(), b.triangleCount());
  EXPECT_EQ(a.name, b.name);
  EXPECT_THROW(loadScene("offices"), InputError);
}

}  // namespace
}  // namespace bv::scenes
