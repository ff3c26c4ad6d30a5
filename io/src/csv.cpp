#include "bv/io/csv.h"

#include <string>
#include <utility>
#include <vector>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::io {
namespace {

bool needsQuotes(const std::string& field) {
  return field.find_first_of(",\"\r\n") != std::string::npos ||
         (!field.empty() && (field.front() == ' ' || field.back() == ' '));
}

// The records of a CSV text, each with the line it starts on.
struct Records {
  std::vector<std::vector<std::string>> fields;
  std::vector<long> lines;
};

// The quoted field whose opening quote is text[i]: `i` moves past its closing quote, `line` past
// the line ends inside it.
std::string quotedField(const std::string& text, std::size_t& i, long& line, const std::string& sourceName) {
  const std::size_t n = text.size();
  std::string field;
  const long quoteLine = line;
  ++i;
  for (;;) {
    if (i >= n) throw InputError("unterminated quoted field", {sourceName, "", "a closing '\"'", quoteLine});
    const char c = text[i];
    if (c == '"') {
      if (i + 1 < n && text[i + 1] == '"') {
        field.push_back('"');
        i += 2;
        continue;
      }
      ++i;
      break;
    }
    if (c == '\n' || (c == '\r' && !(i + 1 < n && text[i + 1] == '\n'))) ++line;
    field.push_back(c);
    ++i;
  }
  if (i < n && text[i] != ',' && text[i] != '\n' && text[i] != '\r')
    throw InputError("text after the closing quote of a field", {sourceName, "", "',' or a line end", line});
  return field;
}

// The unquoted field from text[i] to its terminator (a comma, a line end or the end of the text).
std::string plainField(const std::string& text, std::size_t& i) {
  const std::size_t n = text.size();
  std::string field;
  while (i < n && text[i] != ',' && text[i] != '\n' && text[i] != '\r') field.push_back(text[i++]);
  return field;
}

// The text's records of fields, after a UTF-8 byte order mark if it has one.
Records splitRecords(const std::string& text, const std::string& sourceName) {
  std::size_t i = 0;
  const std::size_t n = text.size();
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) i = 3;
  long line = 1;
  Records records;

  std::vector<std::string> record;
  long recordLine = line;
  bool lastQuoted = false;
  auto endRecord = [&] {
    // A blank line is one unquoted empty field: skipped, as pandas and Python's csv module do.
    if (!(record.size() == 1 && record[0].empty() && !lastQuoted)) {
      records.fields.push_back(std::move(record));
      records.lines.push_back(recordLine);
    }
    record.clear();
  };
  while (i < n) {
    lastQuoted = text[i] == '"';
    record.push_back(lastQuoted ? quotedField(text, i, line, sourceName) : plainField(text, i));
    // The field's terminator.
    if (i >= n) {
      endRecord();
      break;
    }
    if (text[i] == ',') {
      ++i;
      if (i >= n) {  // a trailing comma at the end of the file: one more empty field
        record.emplace_back();
        endRecord();
      }
      continue;
    }
    // A line end: CRLF, LF or a lone CR.
    if (text[i] == '\r' && i + 1 < n && text[i + 1] == '\n') ++i;
    ++i;
    ++line;
    endRecord();
    recordLine = line;
  }
  return records;
}

}  // namespace

CsvTable CsvTable::parse(const std::string& text, const std::string& sourceName) {
  CsvTable table;
  table.source_ = sourceName;
  Records records = splitRecords(text, sourceName);
  if (records.fields.empty()) throw InputError("empty CSV file: no header line", {sourceName, "", "a header line"});
  table.columns_ = std::move(records.fields[0]);
  for (std::size_t a = 0; a < table.columns_.size(); ++a)
    for (std::size_t b = a + 1; b < table.columns_.size(); ++b)
      if (!table.columns_[a].empty() && table.columns_[a] == table.columns_[b])
        throw InputError("duplicate column '" + table.columns_[a] + "'",
                         {sourceName, table.columns_[a], "", records.lines[0]});
  for (std::size_t r = 1; r < records.fields.size(); ++r) {
    if (records.fields[r].size() != table.columns_.size())
      throw InputError("the row has " + std::to_string(records.fields[r].size()) + " fields, the header " +
                           std::to_string(table.columns_.size()),
                       {sourceName, "", std::to_string(table.columns_.size()) + " fields", records.lines[r]});
    table.rows_.push_back(std::move(records.fields[r]));
    table.lines_.push_back(records.lines[r]);
  }
  return table;
}

CsvTable CsvTable::read(const std::string& path) {
  if (!fileExists(path)) throw InputError("CSV file does not exist", {path});
  return parse(readFile(path), path);
}

std::optional<std::size_t> CsvTable::findColumn(const std::string& name) const {
  for (std::size_t c = 0; c < columns_.size(); ++c)
    if (columns_[c] == name) return c;
  return std::nullopt;
}

std::size_t CsvTable::requireColumn(const std::string& name) const {
  if (auto c = findColumn(name)) return *c;
  std::string present;
  for (const auto& c : columns_) present += (present.empty() ? "'" : ", '") + c + "'";
  throw InputError("missing column '" + name + "' (columns present: " + present + ")",
                   {source_, name, "a column named '" + name + "'", 1});
}

std::string formatCsv(const std::vector<std::string>& columns, const std::vector<std::vector<std::string>>& rows) {
  std::string out;
  auto appendRecord = [&](const std::vector<std::string>& record) {
    for (std::size_t f = 0; f < record.size(); ++f) {
      if (f) out.push_back(',');
      // A lone empty field is quoted, or the record would read back as a blank line.
      if (needsQuotes(record[f]) || (record.size() == 1 && record[f].empty())) {
        out.push_back('"');
        for (char c : record[f]) {
          if (c == '"') out.push_back('"');
          out.push_back(c);
        }
        out.push_back('"');
      } else {
        out += record[f];
      }
    }
    out.push_back('\n');
  };
  appendRecord(columns);
  for (const auto& r : rows) {
    BV_CHECK_EQ(r.size(), columns.size());
    appendRecord(r);
  }
  return out;
}

void writeCsv(const std::string& path, const std::vector<std::string>& columns,
              const std::vector<std::vector<std::string>>& rows) {
  writeFileAtomic(path, formatCsv(columns, rows));
}

}  // namespace bv::io
