#pragma once
// A report attachment: what a folder (a training run, an experiment, anything) offers to
// `batvision report` (simreal/report.h) in its attachment.json, so that the report reads no other
// module's files:
//   {"format": "batvision-attachment", "version": 1, "title": "pretrain",
//    "markdown": ["eval.md"],              files of the folder embedded as text, when present
//    "pictures": ["learning_curve.svg"],   SVG files of the folder embedded inline, when present
//    "curves": [{"label": "pretrain", "x": "epoch", "y": "val L1 (normalised depth)",
//                "points": [[1, 0.125], [2, null]]}]}   null: no value at that x
// The report draws the curves of every attachment with the same x and y in one plot. File names
// are plain names inside the folder (no '/', no "..").
#include <string>
#include <utility>
#include <vector>

namespace bv::io {

inline constexpr const char* kAttachmentFile = "attachment.json";

struct AttachmentCurve {
  std::string label, x, y;
  std::vector<std::pair<double, double>> points;  // (x, y); y NaN where there is none
};

struct Attachment {
  std::string title;
  std::vector<std::string> markdown, pictures;
  std::vector<AttachmentCurve> curves;
};

// Writes dir/attachment.json atomically.
void writeAttachment(const std::string& dir, const Attachment& attachment);
// Reads dir/attachment.json; InputError naming the file for a folder without one, a damaged file,
// or a file name that leaves the folder.
Attachment readAttachment(const std::string& dir);

}  // namespace bv::io
