#include "bv/io/attachment.h"

#include <nlohmann/json.hpp>

#include <cmath>

#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::io {

using Json = nlohmann::ordered_json;

void writeAttachment(const std::string& dir, const Attachment& a) {
  Json curves = Json::array();
  for (const AttachmentCurve& c : a.curves) {
    Json points = Json::array();
    for (const auto& [x, y] : c.points) points.push_back({x, std::isfinite(y) ? Json(y) : Json(nullptr)});
    curves.push_back({{"label", c.label}, {"x", c.x}, {"y", c.y}, {"points", points}});
  }
  const Json j{{"format", "batvision-attachment"}, {"version", 1},           {"title", a.title},
               {"markdown", a.markdown},           {"pictures", a.pictures}, {"curves", curves}};
  writeFileAtomic(dir + "/" + kAttachmentFile, j.dump(1) + "\n");
}

namespace {

std::vector<std::string> fileNames(const Json& j, const char* key, const std::string& path) {
  std::vector<std::string> out;
  if (!j.contains(key)) return out;
  for (const Json& v : j.at(key)) {
    const std::string name = v.get<std::string>();
    if (name.empty() || name == "." || name == ".." || name.find('/') != std::string::npos ||
        name.find('\0') != std::string::npos)
      throw InputError("'" + name + "' is not a file name inside the folder", {path, key, "plain file names"});
    out.push_back(name);
  }
  return out;
}

}  // namespace

Attachment readAttachment(const std::string& dir) {
  const std::string path = dir + "/" + kAttachmentFile;
  if (!fileExists(path))
    throw InputError("not an attachment folder (no attachment.json; training runs and experiments write one)", {dir});
  Attachment a;
  try {
    const Json j = Json::parse(readFile(path));
    if (!j.is_object() || !j.contains("format") || j.at("format") != "batvision-attachment")
      throw InputError("is not a batvision attachment", {path, "format", "\"batvision-attachment\""});
    if (!j.contains("version") || j.at("version") != 1) throw InputError("unsupported version", {path, "version", "1"});
    a.title = j.at("title").get<std::string>();
    a.markdown = fileNames(j, "markdown", path);
    a.pictures = fileNames(j, "pictures", path);
    for (const Json& c : j.contains("curves") ? j.at("curves") : Json::array()) {
      AttachmentCurve curve{
          c.at("label").get<std::string>(), c.at("x").get<std::string>(), c.at("y").get<std::string>(), {}};
      for (const Json& p : c.at("points")) {
        if (!p.is_array() || p.size() != 2) throw InputError("a curve point is not [x, y]", {path, "curves"});
        curve.points.emplace_back(p[0].get<double>(), p[1].is_null() ? NAN : p[1].get<double>());
      }
      a.curves.push_back(std::move(curve));
    }
  } catch (const Json::exception& e) {
    throw InputError(std::string("damaged: ") + e.what(), {path});
  }
  return a;
}

}  // namespace bv::io
