#pragma once
// CSV files of the dataset splits (RFC 4180): comma-separated fields, fields in double quotes may
// hold commas, line breaks and doubled quotes (""), LF or CRLF line ends, an optional UTF-8 byte
// order mark, an optional final line end. The first record is the header; columns are looked up
// by name. Malformed input (an unterminated quote, text after a closing quote, a record whose
// field count differs from the header's, duplicate column names) throws bv::InputError with the
// file and the line.
#include <optional>
#include <string>
#include <vector>

namespace bv::io {

class CsvTable {
 public:
  // Parses `text`; `sourceName` names the file in messages.
  static CsvTable parse(const std::string& text, const std::string& sourceName);
  // Reads and parses a file (InputError when it is missing).
  static CsvTable read(const std::string& path);

  const std::string& source() const { return source_; }
  const std::vector<std::string>& columns() const { return columns_; }
  std::size_t rowCount() const { return rows_.size(); }
  const std::vector<std::string>& row(std::size_t r) const { return rows_[r]; }
  // 1-based line of the file where data row r starts (for messages).
  long line(std::size_t r) const { return lines_[r]; }

  // The index of a column, if present.
  std::optional<std::size_t> findColumn(const std::string& name) const;
  // The index of a column; InputError naming the file, the column and the columns present.
  std::size_t requireColumn(const std::string& name) const;

 private:
  std::string source_;
  std::vector<std::string> columns_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<long> lines_;
};

// RFC 4180 text for a header and rows (fields quoted only when they need it; LF line ends).
std::string formatCsv(const std::vector<std::string>& columns, const std::vector<std::vector<std::string>>& rows);
// Writes formatCsv(...) atomically.
void writeCsv(const std::string& path, const std::vector<std::string>& columns,
              const std::vector<std::vector<std::string>>& rows);

}  // namespace bv::io
