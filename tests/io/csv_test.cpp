#include "bv/io/csv.h"

#include <gtest/gtest.h>

#include "bv/core/error.h"

#include "../temp_dir.h"

namespace bv::io {
namespace {

TEST(Csv, ParsesQuotesCrlfEmbeddedLineBreaksAndBom) {
  const std::string text =
      "\xEF\xBB\xBF,audio path,\"audio file name\",note\r\n"
      "0,audio,a_1.wav,\"has, comma\"\r\n"
      "1,audio,\"a \"\"2\"\".wav\",\"two\r\nlines\"\r\n"
      "\r\n"
      "2,,a_3.wav,\n";
  const CsvTable t = CsvTable::parse(text, "split.csv");
  ASSERT_EQ(t.columns(), (std::vector<std::string>{"", "audio path", "audio file name", "note"}));
  ASSERT_EQ(t.rowCount(), 3u);
  EXPECT_EQ(t.row(0), (std::vector<std::string>{"0", "audio", "a_1.wav", "has, comma"}));
  EXPECT_EQ(t.row(1), (std::vector<std::string>{"1", "audio", "a \"2\".wav", "two\r\nlines"}));
  EXPECT_EQ(t.row(2), (std::vector<std::string>{"2", "", "a_3.wav", ""}));
  EXPECT_EQ(t.line(0), 2);
  EXPECT_EQ(t.line(1), 3);
  EXPECT_EQ(t.line(2), 6);  // after the two-line field and the blank line
  EXPECT_EQ(*t.findColumn("audio file name"), 2u);
  EXPECT_FALSE(t.findColumn("depth path"));
}

TEST(Csv, NoFinalLineEndAndLoneCarriageReturns) {
  const CsvTable t = CsvTable::parse("a,b\r1,2\r3,4", "mac.csv");
  ASSERT_EQ(t.rowCount(), 2u);
  EXPECT_EQ(t.row(1), (std::vector<std::string>{"3", "4"}));
}

void expectError(const std::string& text, const std::string& needle) {
  try {
    CsvTable::parse(text, "bad.csv");
    ADD_FAILURE() << "no error for: " << text;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.csv"), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

TEST(Csv, MalformedFilesNameTheFileAndLine) {
  expectError("", "empty CSV");
  expectError("a,b\n1,\"open\n2,3\n", "bad.csv:2: unterminated quoted field");
  expectError("a,b\n1,\"x\"y\n", "bad.csv:2: text after the closing quote");
  expectError("a,b\n1,2\n1,2,3\n", "bad.csv:3: the row has 3 fields, the header 2");
  expectError("a,a\n1,2\n", "duplicate column 'a'");
  const CsvTable t = CsvTable::parse("x,y\n1,2\n", "cols.csv");
  try {
    t.requireColumn("depth path");
    FAIL();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("cols.csv"), std::string::npos) << what;
    EXPECT_NE(what.find("missing column 'depth path'"), std::string::npos) << what;
    EXPECT_NE(what.find("'x', 'y'"), std::string::npos) << what;
  }
}

TEST(Csv, WrittenFilesReadBackEqual) {
  testing::TempDir dir;
  const std::vector<std::string> columns = {"audio path", "note", "empty"};
  const std::vector<std::vector<std::string>> rows = {
      {"a,b", "say \"hi\"", ""}, {"line\nbreak", " padded ", "x"}, {"plain", "", ""}};
  writeCsv(dir.file("t.csv"), columns, rows);
  const CsvTable t = CsvTable::read(dir.file("t.csv"));
  EXPECT_EQ(t.columns(), columns);
  ASSERT_EQ(t.rowCount(), rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) EXPECT_EQ(t.row(r), rows[r]);
  // A one-column table whose value is empty must not turn into a blank (skipped) line.
  writeCsv(dir.file("one.csv"), {"only"}, {{""}, {"v"}});
  EXPECT_EQ(CsvTable::read(dir.file("one.csv")).rowCount(), 2u);
}

}  // namespace
}  // namespace bv::io
