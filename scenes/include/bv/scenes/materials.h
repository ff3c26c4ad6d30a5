#pragma once
// The acoustic material library and the rules that map names found in imported meshes to it.
//
// The library is a JSON data file (scenes/data/materials.json by default) read with
// bv::ConfigNode, so an unknown or misspelled key is an error naming the file and the key. Each
// material carries 8 octave bands (125 Hz ... 16 kHz) of absorption and scattering, an optional
// transmission that must be 0 in every band when given (the renderer does not model sound through
// surfaces, so a transmitting material is refused), a grayscale albedo, and a citation for every value.
//
// The mapping file (scenes/data/material_mapping.json by default) holds rules tried in order,
// first match wins: {"pattern": <ECMAScript regex, searched case-insensitively>, "material":
// <library name>, "label": <optional label name>}. A name equal to a library material name
// (optionally followed by '#<suffix>', as jittered copies are named) maps to it before any rule.
#include <cstdint>
#include <map>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "bv/scenes/scene.h"

namespace bv {
class ConfigNode;
class Rng;
}  // namespace bv

namespace bv::scenes {

// Where the shipped data files live: the source tree's scenes/data (passed in by CMake), or
// $BATVISION_SCENES_DATA when set (an installed or relocated copy).
std::string dataDirectory();
std::string defaultMaterialLibraryPath();  // <data>/materials.json
std::string defaultMappingPath();          // <data>/material_mapping.json

class MaterialLibrary {
 public:
  // Throws IoError / ConfigError (file, key) for a missing file, an unknown key, a band list of
  // the wrong length, a coefficient outside [0, 1] or a value without its source.
  static MaterialLibrary load(const std::string& path);
  // The same from a parsed document (root.file() names it).
  static MaterialLibrary fromConfig(const ConfigNode& root);
  // The shipped library, loaded once per process (thread-safe).
  static const MaterialLibrary& shipped();

  bool contains(const std::string& name) const;
  // Throws InputError naming the library file and the known materials.
  const Material& get(const std::string& name) const;
  const std::vector<Material>& materials() const { return materials_; }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::vector<Material> materials_;
};

// Domain randomisation bounds. Each jittered copy draws one absorption factor for all bands
// (keeping the spectral shape), one additive scattering offset and one additive albedo offset,
// each uniform in [-bound, +bound], then clamps absorption to [0, 0.99] and the others to [0, 1].
struct MaterialJitter {
  double absorptionRelative = 0.0;  // absorption *= 1 + u * absorptionRelative
  double scatteringAbsolute = 0.0;  // scattering += u * scatteringAbsolute
  double albedoAbsolute = 0.0;      // albedo += u * albedoAbsolute
  bool active() const { return absorptionRelative > 0 || scatteringAbsolute > 0 || albedoAbsolute > 0; }
};
// A jittered copy named "<name>#<suffix>", its source noting the jitter.
Material jitterMaterial(const Material& base, const MaterialJitter& jitter, Rng& rng, const std::string& suffix);
// The library name of a possibly jittered material name ("carpet_on_concrete#3" -> "carpet_on_concrete").
std::string baseMaterialName(const std::string& name);

class MaterialMapping {
 public:
  struct Rule {
    std::string pattern;
    std::regex regex;
    std::string material;
    std::optional<Label> label;
  };
  struct Match {
    std::string material;  // a library name
    Label label = Label::Other;
    bool defaulted = false;  // no rule matched; the configured default was used
  };

  // Checks that every rule's material exists in `library`; ConfigError naming the rule otherwise.
  static MaterialMapping load(const std::string& path, const MaterialLibrary& library);
  static MaterialMapping fromConfig(const ConfigNode& root, const MaterialLibrary& library);
  static MaterialMapping shipped();

  // Tries the material name, then the object name, against the exact library names and then the
  // rules. Throws InputError (context: `file`) when nothing matches and no default is set.
  Match map(const std::string& materialName, const std::string& objectName, const std::string& file) const;

  void setDefault(std::optional<std::string> material) { defaultMaterial_ = std::move(material); }
  const std::optional<std::string>& defaultMaterial() const { return defaultMaterial_; }
  const std::vector<Rule>& rules() const { return rules_; }

 private:
  std::string file_;
  std::vector<Rule> rules_;
  std::vector<std::string> libraryNames_;
  std::optional<std::string> defaultMaterial_;
};

}  // namespace bv::scenes
