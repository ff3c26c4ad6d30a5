// Report attachments (bv/io/attachment.h): what a folder writes is what the report reads, and a
// missing, damaged or escaping attachment is one clear error naming the file.
#include "bv/io/attachment.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bv/core/error.h"
#include "bv/core/fs.h"

#include "../temp_dir.h"

namespace bv::io {
namespace {

TEST(Attachment, RoundTripsWithMissingValues) {
  testing::TempDir tmp;
  const Attachment a{"Run x", {"eval.md"}, {"a.svg", "b.svg"}, {{"x", "epoch", "val L1", {{1, 0.5}, {2, NAN}}}}};
  writeAttachment(tmp.path(), a);
  const Attachment b = readAttachment(tmp.path());
  EXPECT_EQ(b.title, "Run x");
  EXPECT_EQ(b.markdown, a.markdown);
  EXPECT_EQ(b.pictures, a.pictures);
  ASSERT_EQ(b.curves.size(), 1u);
  EXPECT_EQ(b.curves[0].label, "x");
  EXPECT_EQ(b.curves[0].x, "epoch");
  EXPECT_EQ(b.curves[0].y, "val L1");
  ASSERT_EQ(b.curves[0].points.size(), 2u);
  EXPECT_EQ(b.curves[0].points[0], std::make_pair(1.0, 0.5));
  EXPECT_TRUE(std::isnan(b.curves[0].points[1].second));
}

TEST(Attachment, RefusesWhatIsNotOne) {
  testing::TempDir tmp;
  auto message = [&](const std::string& text) {
    if (!text.empty()) writeFileAtomic(tmp.file("attachment.json"), text);
    try {
      (void)readAttachment(tmp.path());
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message("").find("not an attachment folder"), std::string::npos);
  EXPECT_NE(message("{\"format\": \"batvision-attachment\", \"version\": 1").find("attachment.json: damaged"),
            std::string::npos);
  EXPECT_NE(message("{\"format\": \"other\", \"version\": 1, \"title\": \"t\"}").find("format"), std::string::npos);
  EXPECT_NE(message("{\"format\": \"batvision-attachment\", \"version\": 2, \"title\": \"t\"}").find("version"),
            std::string::npos);
  for (const char* name : {"../x.md", "/etc/passwd", "..", "a/b.svg", ""})
    EXPECT_NE(
        message(
            std::string("{\"format\": \"batvision-attachment\", \"version\": 1, \"title\": \"t\", \"pictures\": [\"") +
            name + "\"]}")
            .find("is not a file name inside the folder"),
        std::string::npos)
        << name;
}

}  // namespace
}  // namespace bv::io
