#include "bv/scenes/materials.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <system_error>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/rng.h"

namespace bv::scenes {
namespace {

BandArray readBands(const ConfigNode& node, const std::string& key, bool required, double hi) {
  BandArray out{};
  if (!required && !node.has(key)) return out;
  const auto values = node.require<std::vector<double>>(key);
  if (values.size() != static_cast<std::size_t>(kNumBands))
    node.fail(key, "has " + std::to_string(values.size()) + " values",
              std::to_string(kNumBands) + " octave bands 125 Hz ... 16 kHz");
  for (int b = 0; b < kNumBands; ++b) {
    if (!(values[b] >= 0.0 && values[b] <= hi))
      node.fail(key, "band " + std::to_string(b) + " is " + std::to_string(values[b]),
                "a value in [0, " + std::to_string(hi) + "]");
    out[b] = static_cast<float>(values[b]);
  }
  return out;
}

std::string requireSource(const ConfigNode& node, const std::string& key) {
  const auto text = node.require<std::string>(key);
  if (text.empty()) node.fail(key, "is empty", "a citation of where the values come from");
  return text;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

std::string dataDirectory() {
  // The environment first (a relocated copy), then the tree this executable is installed in
  // (`cmake --install`: <prefix>/bin/batvision and <prefix>/share/batvision/scenes), then the
  // source tree it was built from.
  if (const char* dir = std::getenv("BATVISION_SCENES_DATA"); dir && *dir) return dir;
  static const std::string installed = [] {
    std::error_code ec;
    const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) return std::string();
    const std::filesystem::path dir = (self.parent_path() / BV_SCENES_INSTALLED_RELATIVE).lexically_normal();
    return std::filesystem::is_regular_file(dir / "materials.json", ec) ? dir.string() : std::string();
  }();
  return installed.empty() ? std::string(BV_SCENES_DATA_DIR) : installed;
}
std::string defaultMaterialLibraryPath() {
  return dataDirectory() + "/materials.json";
}
std::string defaultMappingPath() {
  return dataDirectory() + "/material_mapping.json";
}

MaterialLibrary MaterialLibrary::load(const std::string& path) {
  return fromConfig(ConfigNode::parseFile(path));
}

MaterialLibrary MaterialLibrary::fromConfig(const ConfigNode& root) {
  if (root.require<std::string>("format") != "batvision-materials")
    root.fail("format", "is not a batvision material library", "\"batvision-materials\"");
  if (root.require<int>("version") != 1) root.fail("version", "unsupported version", "1");
  const auto centres = root.require<std::vector<double>>("band_centres_hz");
  if (centres.size() != kBandCentresHz.size() || !std::equal(centres.begin(), centres.end(), kBandCentresHz.begin()))
    root.fail("band_centres_hz", "does not list the project's bands", "[125, 250, 500, 1000, 2000, 4000, 8000, 16000]");
  const ConfigNode sources = root.child("sources");
  std::map<std::string, std::string> sourceText;
  for (const std::string& key : sources.keys()) sourceText[key] = sources.require<std::string>(key);

  MaterialLibrary lib;
  lib.file_ = root.file();
  for (const auto& [name, m] : root.child("materials").members()) {
    Material mat;
    mat.name = name;
    const std::string description = m.get("description", "");
    mat.absorption = readBands(m, "absorption", true, 1.0);
    mat.scattering = readBands(m, "scattering", true, 1.0);
    mat.transmission = readBands(m, "transmission", false, 1.0);
    // The renderer does not model sound through surfaces: a transmitting material is refused.
    for (int b = 0; b < kNumBands; ++b)
      if (mat.transmission[b] != 0.0f)
        m.fail("transmission",
               "band " + std::to_string(b) + " is " + std::to_string(mat.transmission[b]) +
                   ": the renderer does not model transmission through surfaces",
               "0 in every band (an opaque surface)");
    mat.albedo = static_cast<float>(m.require<double>("albedo"));
    if (!(mat.albedo >= 0.0f && mat.albedo <= 1.0f)) m.fail("albedo", "out of range", "a value in [0, 1]");
    std::string source = "absorption: " + requireSource(m, "absorption_source") +
                         "; scattering: " + requireSource(m, "scattering_source") +
                         "; albedo: " + requireSource(m, "albedo_source");
    if (m.has("transmission")) source += "; transmission: " + requireSource(m, "transmission_source");
    // Every "key:" or bare key that names an entry of "sources" must exist there, so that a
    // citation cannot point at nothing.
    for (const char* k : {"absorption_source", "scattering_source", "albedo_source"}) {
      const std::string text = m.get<std::string>(k, "");
      const auto colon = text.find(':');
      const std::string head = text.substr(0, colon == std::string::npos ? text.size() : colon);
      if (colon != std::string::npos && head != "proxy" && head != "modelling choice" && !sourceText.count(head))
        m.fail(k, "cites unknown source '" + head + "'", "a key of \"sources\"");
    }
    (void)description;
    mat.source = source;
    lib.materials_.push_back(std::move(mat));
  }
  if (lib.materials_.empty()) root.fail("materials", "no materials", "at least one material");
  root.finish();
  return lib;
}

const MaterialLibrary& MaterialLibrary::shipped() {
  static std::once_flag once;
  static MaterialLibrary lib;
  std::call_once(once, [] { lib = load(defaultMaterialLibraryPath()); });
  return lib;
}

bool MaterialLibrary::contains(const std::string& name) const {
  return std::any_of(materials_.begin(), materials_.end(), [&](const Material& m) { return m.name == name; });
}

const Material& MaterialLibrary::get(const std::string& name) const {
  for (const Material& m : materials_)
    if (m.name == name) return m;
  std::string known;
  for (const Material& m : materials_) known += (known.empty() ? "" : ", ") + m.name;
  throw InputError("unknown material '" + name + "'", {file_, "material", "one of: " + known});
}

std::string baseMaterialName(const std::string& name) {
  return name.substr(0, name.find('#'));
}

Material jitterMaterial(const Material& base, const MaterialJitter& jitter, Rng& rng, const std::string& suffix) {
  Material m = base;
  m.name = baseMaterialName(base.name) + "#" + suffix;
  const double fa = 1.0 + rng.uniform(-1.0, 1.0) * jitter.absorptionRelative;
  const double ds = rng.uniform(-1.0, 1.0) * jitter.scatteringAbsolute;
  const double dl = rng.uniform(-1.0, 1.0) * jitter.albedoAbsolute;
  for (int b = 0; b < kNumBands; ++b) {
    m.absorption[b] = static_cast<float>(std::clamp(base.absorption[b] * fa, 0.0, 0.99));
    m.scattering[b] = static_cast<float>(std::clamp(base.scattering[b] + ds, 0.0, 1.0));
  }
  m.albedo = static_cast<float>(std::clamp(base.albedo + dl, 0.0, 1.0));
  m.source = base.source + "; jittered (absorption x" + std::to_string(fa) + ", scattering " + std::to_string(ds) +
             ", albedo " + std::to_string(dl) + ")";
  return m;
}

MaterialMapping MaterialMapping::load(const std::string& path, const MaterialLibrary& library) {
  return fromConfig(ConfigNode::parseFile(path), library);
}

MaterialMapping MaterialMapping::fromConfig(const ConfigNode& root, const MaterialLibrary& library) {
  if (root.require<std::string>("format") != "batvision-material-mapping")
    root.fail("format", "is not a batvision material mapping", "\"batvision-material-mapping\"");
  if (root.require<int>("version") != 1) root.fail("version", "unsupported version", "1");
  root.get("comment", "");
  MaterialMapping mapping;
  mapping.file_ = root.file();
  for (const Material& m : library.materials()) mapping.libraryNames_.push_back(m.name);
  for (const ConfigNode& r : root.childArray("rules")) {
    Rule rule;
    rule.pattern = r.require<std::string>("pattern");
    try {
      rule.regex = std::regex(rule.pattern, std::regex::ECMAScript | std::regex::icase);
    } catch (const std::regex_error& e) {
      r.fail("pattern", std::string("not a valid regular expression: ") + e.what());
    }
    rule.material = r.require<std::string>("material");
    if (!library.contains(rule.material)) r.fail("material", "'" + rule.material + "' is not in " + library.file());
    if (r.has("label")) {
      try {
        rule.label = labelFromName(r.require<std::string>("label"));
      } catch (const InputError& e) {
        r.fail("label", e.message(), e.context().expected);
      }
    }
    mapping.rules_.push_back(std::move(rule));
  }
  if (root.has("default")) {
    const auto d = root.require<std::string>("default");
    if (!library.contains(d)) root.fail("default", "'" + d + "' is not in " + library.file());
    mapping.defaultMaterial_ = d;
  }
  root.finish();
  return mapping;
}

MaterialMapping MaterialMapping::shipped() {
  return load(defaultMappingPath(), MaterialLibrary::shipped());
}

MaterialMapping::Match MaterialMapping::map(const std::string& materialName, const std::string& objectName,
                                            const std::string& file) const {
  // Our own exports name objects "<label>_<object>_<run>": keep that label for exact names.
  Label prefixLabel = Label::Other;
  const std::string objectLower = lower(objectName);
  for (int i = 1; i < static_cast<int>(Label::kCount); ++i) {
    const std::string l = labelName(static_cast<Label>(i));
    if (objectLower.compare(0, l.size() + 1, l + "_") == 0) prefixLabel = static_cast<Label>(i);
  }
  for (const std::string* name : {&materialName, &objectName}) {
    const std::string base = baseMaterialName(*name);
    for (const std::string& lib : libraryNames_)
      if (lower(base) == lower(lib)) return {lib, prefixLabel, false};
  }
  for (const std::string* name : {&materialName, &objectName}) {
    if (name->empty()) continue;
    for (const Rule& rule : rules_)
      if (std::regex_search(*name, rule.regex)) return {rule.material, rule.label.value_or(Label::Other), false};
  }
  if (defaultMaterial_) return {*defaultMaterial_, Label::Other, true};
  throw InputError(
      "no material rule matches material '" + materialName + "' of object '" + objectName + "' (rules: " + file_ + ")",
      {file, "material",
       "a name matching a rule, a .scene.json sidecar, or a default material (--default-material of "
       "make-scene and simulate; for make-dataset, convert the mesh with make-scene first)"});
}

}  // namespace bv::scenes
