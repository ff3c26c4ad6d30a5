#include "bv/io/npy.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::io {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr std::size_t kMagicSize = 6;

bool hostIsLittleEndian() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

[[noreturn]] void fail(const std::string& source, const std::string& message) {
  throw InputError(message, {source, "", "a NumPy .npy file"});
}

std::string shapeText(const std::vector<std::size_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    s += std::to_string(shape[i]);
    if (i + 1 < shape.size() || shape.size() == 1) s += ",";
    if (i + 1 < shape.size()) s += " ";
  }
  return s + ")";
}

// The header is a Python dict literal; this parser accepts exactly what NumPy's own
// (ast.literal_eval based) reader accepts for simple dtypes: string keys, string / bool / tuple
// of integers values, optional trailing comma, whitespace anywhere between tokens.
class HeaderParser {
 public:
  HeaderParser(std::string_view text, const std::string& source) : text_(text), source_(source) {}

  struct Header {
    std::string descr;
    bool fortranOrder = false;
    std::vector<std::size_t> shape;
  };

  Header parse() {
    Header h;
    bool haveDescr = false, haveFortran = false, haveShape = false;
    skipSpace();
    expect('{');
    for (;;) {
      skipSpace();
      if (peek() == '}') {
        ++pos_;
        break;
      }
      const std::string key = parseString();
      skipSpace();
      expect(':');
      skipSpace();
      if (key == "descr") {
        if (haveDescr) bad("duplicate key 'descr'");
        if (peek() == '[') bad("structured dtypes (a list in 'descr') are not supported");
        h.descr = parseString();
        haveDescr = true;
      } else if (key == "fortran_order") {
        if (haveFortran) bad("duplicate key 'fortran_order'");
        h.fortranOrder = parseBool();
        haveFortran = true;
      } else if (key == "shape") {
        if (haveShape) bad("duplicate key 'shape'");
        h.shape = parseShape();
        haveShape = true;
      } else {
        bad("unexpected key '" + key + "' (a .npy header has exactly 'descr', 'fortran_order', 'shape')");
      }
      skipSpace();
      if (peek() == ',') {
        ++pos_;
      } else if (peek() != '}') {
        bad("expected ',' or '}'");
      }
    }
    skipSpace();
    if (pos_ != text_.size()) bad("unexpected text after the header dict");
    if (!haveDescr) bad("the header lacks 'descr'");
    if (!haveFortran) bad("the header lacks 'fortran_order'");
    if (!haveShape) bad("the header lacks 'shape'");
    return h;
  }

 private:
  [[noreturn]] void bad(const std::string& what) const {
    fail(source_, "malformed .npy header at character " + std::to_string(pos_) + ": " + what + " in \"" +
                      std::string(text_.substr(0, std::min<std::size_t>(text_.size(), 200))) + "\"");
  }
  char peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }
  void skipSpace() {
    while (pos_ < text_.size() &&
           (text_[pos_] == ' ' || text_[pos_] == '\t' || text_[pos_] == '\n' || text_[pos_] == '\r'))
      ++pos_;
  }
  void expect(char c) {
    if (peek() != c) bad(std::string("expected '") + c + "'");
    ++pos_;
  }
  std::string parseString() {
    const char quote = peek();
    if (quote != '\'' && quote != '"') bad("expected a quoted string");
    ++pos_;
    const std::size_t begin = pos_;
    while (pos_ < text_.size() && text_[pos_] != quote) {
      if (text_[pos_] == '\\') bad("escape sequences are not expected in a .npy header");
      ++pos_;
    }
    if (pos_ >= text_.size()) bad("unterminated string");
    std::string s(text_.substr(begin, pos_ - begin));
    ++pos_;
    return s;
  }
  bool parseBool() {
    if (text_.substr(pos_, 4) == "True") {
      pos_ += 4;
      return true;
    }
    if (text_.substr(pos_, 5) == "False") {
      pos_ += 5;
      return false;
    }
    bad("expected True or False");
  }
  std::vector<std::size_t> parseShape() {
    expect('(');
    std::vector<std::size_t> shape;
    for (;;) {
      skipSpace();
      if (peek() == ')') {
        ++pos_;
        break;
      }
      if (peek() < '0' || peek() > '9') bad("expected a non-negative integer in 'shape'");
      std::uint64_t v = 0;
      while (peek() >= '0' && peek() <= '9') {
        const unsigned digit = static_cast<unsigned>(peek() - '0');
        if (v > (std::numeric_limits<std::uint64_t>::max() - digit) / 10) bad("dimension too large");
        v = v * 10 + digit;
        ++pos_;
      }
      if (peek() == 'L' || peek() == 'l') ++pos_;  // Python 2 long literal
      shape.push_back(static_cast<std::size_t>(v));
      skipSpace();
      if (peek() == ',') {
        ++pos_;
      } else if (peek() != ')') {
        bad("expected ',' or ')' in 'shape'");
      }
    }
    return shape;
  }

  std::string_view text_;
  const std::string& source_;
  std::size_t pos_ = 0;
};

struct Descr {
  NpyDtype dtype;
  bool swap;  // file byte order differs from the host's
};

Descr parseDescr(const std::string& descr, const std::string& source) {
  auto unsupported = [&](const std::string& why) -> Descr {
    throw InputError("unsupported .npy dtype '" + descr + "': " + why,
                     {source, "descr", "bool, int8..int64, uint8..uint64, float16, float32 or float64"});
  };
  if (descr.size() < 3) unsupported("too short");
  const char order = descr[0];
  if (order != '<' && order != '>' && order != '|' && order != '=') unsupported("unknown byte order");
  const char kind = descr[1];
  const std::string sizeText = descr.substr(2);
  if (!std::all_of(sizeText.begin(), sizeText.end(), [](char c) { return c >= '0' && c <= '9'; }))
    unsupported("not a simple dtype");
  const int size = std::stoi(sizeText);
  std::optional<NpyDtype> dtype;
  switch (kind) {
    case 'b':
      if (size == 1) dtype = NpyDtype::Bool;
      break;
    case 'i':
      if (size == 1) dtype = NpyDtype::Int8;
      if (size == 2) dtype = NpyDtype::Int16;
      if (size == 4) dtype = NpyDtype::Int32;
      if (size == 8) dtype = NpyDtype::Int64;
      break;
    case 'u':
      if (size == 1) dtype = NpyDtype::UInt8;
      if (size == 2) dtype = NpyDtype::UInt16;
      if (size == 4) dtype = NpyDtype::UInt32;
      if (size == 8) dtype = NpyDtype::UInt64;
      break;
    case 'f':
      if (size == 2) dtype = NpyDtype::Float16;
      if (size == 4) dtype = NpyDtype::Float32;
      if (size == 8) dtype = NpyDtype::Float64;
      break;
    default:
      unsupported("unsupported kind '" + std::string(1, kind) + "'");
  }
  if (!dtype) unsupported("unsupported item size");
  if (order == '|' && size > 1) unsupported("'|' (no byte order) on a multi-byte type");
  const bool fileLittle = order == '<' || (order == '=' && hostIsLittleEndian());
  const bool swap = size > 1 && order != '|' && fileLittle != hostIsLittleEndian();
  return {*dtype, swap};
}

std::uint32_t readLittle(std::string_view bytes, std::size_t offset, std::size_t n) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < n; ++i)
    v |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[offset + i])) << (8 * i);
  return v;
}

float halfToFloat(std::uint16_t h) {
  const std::uint32_t sign = (h >> 15) & 1u;
  const std::uint32_t exponent = (h >> 10) & 0x1fu;
  const std::uint32_t mantissa = h & 0x3ffu;
  float magnitude;
  if (exponent == 0) {
    magnitude = std::ldexp(static_cast<float>(mantissa), -24);  // subnormal (or zero)
  } else if (exponent == 31) {
    magnitude = mantissa ? std::numeric_limits<float>::quiet_NaN() : std::numeric_limits<float>::infinity();
  } else {
    magnitude = std::ldexp(static_cast<float>(mantissa | 0x400u), static_cast<int>(exponent) - 25);
  }
  return sign ? -magnitude : magnitude;
}

template <typename T>
T loadAs(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <typename Out>
std::vector<Out> convertAll(const NpyArray& a) {
  const std::size_t n = a.elementCount();
  const std::size_t item = npyItemSize(a.dtype);
  std::vector<Out> out(n);
  const unsigned char* p = a.bytes.data();
  for (std::size_t i = 0; i < n; ++i, p += item) {
    switch (a.dtype) {
      case NpyDtype::Bool:
        out[i] = *p ? Out(1) : Out(0);
        break;
      case NpyDtype::Int8:
        out[i] = static_cast<Out>(loadAs<std::int8_t>(p));
        break;
      case NpyDtype::Int16:
        out[i] = static_cast<Out>(loadAs<std::int16_t>(p));
        break;
      case NpyDtype::Int32:
        out[i] = static_cast<Out>(loadAs<std::int32_t>(p));
        break;
      case NpyDtype::Int64:
        out[i] = static_cast<Out>(loadAs<std::int64_t>(p));
        break;
      case NpyDtype::UInt8:
        out[i] = static_cast<Out>(loadAs<std::uint8_t>(p));
        break;
      case NpyDtype::UInt16:
        out[i] = static_cast<Out>(loadAs<std::uint16_t>(p));
        break;
      case NpyDtype::UInt32:
        out[i] = static_cast<Out>(loadAs<std::uint32_t>(p));
        break;
      case NpyDtype::UInt64:
        out[i] = static_cast<Out>(loadAs<std::uint64_t>(p));
        break;
      case NpyDtype::Float16:
        out[i] = static_cast<Out>(halfToFloat(loadAs<std::uint16_t>(p)));
        break;
      case NpyDtype::Float32:
        out[i] = static_cast<Out>(loadAs<float>(p));
        break;
      case NpyDtype::Float64:
        out[i] = static_cast<Out>(loadAs<double>(p));
        break;
    }
  }
  return out;
}

std::string descrFor(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::Bool:
      return "|b1";
    case NpyDtype::Int8:
      return "|i1";
    case NpyDtype::UInt8:
      return "|u1";
    case NpyDtype::Int16:
      return "<i2";
    case NpyDtype::Int32:
      return "<i4";
    case NpyDtype::Int64:
      return "<i8";
    case NpyDtype::UInt16:
      return "<u2";
    case NpyDtype::UInt32:
      return "<u4";
    case NpyDtype::UInt64:
      return "<u8";
    case NpyDtype::Float16:
      return "<f2";
    case NpyDtype::Float32:
      return "<f4";
    case NpyDtype::Float64:
      return "<f8";
  }
  return "";
}

}  // namespace

std::size_t npyItemSize(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::Bool:
    case NpyDtype::Int8:
    case NpyDtype::UInt8:
      return 1;
    case NpyDtype::Int16:
    case NpyDtype::UInt16:
    case NpyDtype::Float16:
      return 2;
    case NpyDtype::Int32:
    case NpyDtype::UInt32:
    case NpyDtype::Float32:
      return 4;
    case NpyDtype::Int64:
    case NpyDtype::UInt64:
    case NpyDtype::Float64:
      return 8;
  }
  return 0;
}

const char* npyDtypeName(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::Bool:
      return "bool";
    case NpyDtype::Int8:
      return "int8";
    case NpyDtype::Int16:
      return "int16";
    case NpyDtype::Int32:
      return "int32";
    case NpyDtype::Int64:
      return "int64";
    case NpyDtype::UInt8:
      return "uint8";
    case NpyDtype::UInt16:
      return "uint16";
    case NpyDtype::UInt32:
      return "uint32";
    case NpyDtype::UInt64:
      return "uint64";
    case NpyDtype::Float16:
      return "float16";
    case NpyDtype::Float32:
      return "float32";
    case NpyDtype::Float64:
      return "float64";
  }
  return "?";
}

std::size_t NpyArray::elementCount() const {
  std::size_t n = 1;
  for (std::size_t d : shape) n *= d;
  return n;
}

std::vector<double> NpyArray::toDouble() const {
  return convertAll<double>(*this);
}
std::vector<float> NpyArray::toFloat() const {
  return convertAll<float>(*this);
}

namespace detail {
void checkNpyAccess(const NpyArray& array, NpyDtype wanted) {
  BV_CHECK_MSG(array.dtype == wanted,
               std::string("array holds ") + npyDtypeName(array.dtype) + ", accessed as " + npyDtypeName(wanted));
  BV_CHECK_EQ(array.bytes.size(), array.elementCount() * npyItemSize(array.dtype));
}

NpyArray makeNpyArray(NpyDtype dtype, const std::vector<std::size_t>& shape, const void* data, std::size_t count) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = shape;
  BV_CHECK_EQ(a.elementCount(), count);
  a.bytes.resize(count * npyItemSize(dtype));
  if (count) std::memcpy(a.bytes.data(), data, a.bytes.size());
  return a;
}
}  // namespace detail

NpyArray parseNpy(std::string_view bytes, const std::string& sourceName) {
  if (bytes.size() < kMagicSize || bytes.substr(0, kMagicSize) != std::string_view(kMagic, kMagicSize))
    fail(sourceName, "not a .npy file (the magic string \\x93NUMPY is missing)");
  if (bytes.size() < 8) fail(sourceName, "truncated .npy file: no format version");
  const int major = static_cast<unsigned char>(bytes[6]);
  const int minor = static_cast<unsigned char>(bytes[7]);
  std::size_t lengthBytes;
  if (major == 1 && minor == 0) {
    lengthBytes = 2;
  } else if ((major == 2 || major == 3) && minor == 0) {
    lengthBytes = 4;
  } else {
    fail(sourceName, "unsupported .npy format version " + std::to_string(major) + "." + std::to_string(minor) +
                         " (supported: 1.0, 2.0, 3.0)");
  }
  const std::size_t lengthAt = 8;
  if (bytes.size() < lengthAt + lengthBytes) fail(sourceName, "truncated .npy file: no header length");
  const std::size_t headerLength = readLittle(bytes, lengthAt, lengthBytes);
  const std::size_t headerAt = lengthAt + lengthBytes;
  if (bytes.size() - headerAt < headerLength)
    fail(sourceName, "truncated .npy header: it announces " + std::to_string(headerLength) + " bytes, the file holds " +
                         std::to_string(bytes.size() - headerAt));
  const HeaderParser::Header header = HeaderParser(bytes.substr(headerAt, headerLength), sourceName).parse();
  const Descr descr = parseDescr(header.descr, sourceName);

  NpyArray a;
  a.dtype = descr.dtype;
  a.shape = header.shape;
  const std::size_t item = npyItemSize(a.dtype);
  std::size_t count = 1;
  for (std::size_t d : a.shape) {
    if (d != 0 && count > std::numeric_limits<std::size_t>::max() / item / d)
      fail(sourceName, "the shape " + shapeText(a.shape) + " is too large");
    count *= d;
  }
  const std::size_t dataAt = headerAt + headerLength;
  const std::size_t expected = count * item;
  const std::size_t available = bytes.size() - dataAt;
  if (available < expected)
    fail(sourceName, "truncated .npy data: shape " + shapeText(a.shape) + " of " + npyDtypeName(a.dtype) + " needs " +
                         std::to_string(expected) + " bytes, the file holds " + std::to_string(available));
  if (available > expected)
    fail(sourceName, "malformed .npy file: " + std::to_string(available - expected) +
                         " bytes follow the data of shape " + shapeText(a.shape) + " of " + npyDtypeName(a.dtype));

  a.bytes.resize(expected);
  const unsigned char* src = reinterpret_cast<const unsigned char*>(bytes.data()) + dataAt;
  if (!header.fortranOrder || a.shape.size() < 2) {
    if (expected) std::memcpy(a.bytes.data(), src, expected);
  } else {
    // Walk the C-order multi-index as an odometer (last index fastest) and fetch each element from
    // its Fortran-order offset (first index fastest).
    const std::size_t rank = a.shape.size();
    std::vector<std::size_t> fortranStride(rank);
    std::size_t stride = 1;
    for (std::size_t k = 0; k < rank; ++k) {
      fortranStride[k] = stride;
      stride *= a.shape[k];
    }
    std::vector<std::size_t> index(rank, 0);
    std::size_t fortranOffset = 0;
    for (std::size_t c = 0; c < count; ++c) {
      std::memcpy(a.bytes.data() + c * item, src + fortranOffset * item, item);
      for (std::size_t k = rank; k-- > 0;) {
        if (++index[k] < a.shape[k]) {
          fortranOffset += fortranStride[k];
          break;
        }
        fortranOffset -= (a.shape[k] - 1) * fortranStride[k];
        index[k] = 0;
      }
    }
  }
  if (descr.swap)
    for (std::size_t i = 0; i < count; ++i) std::reverse(a.bytes.begin() + i * item, a.bytes.begin() + (i + 1) * item);
  return a;
}

NpyArray readNpy(const std::string& path) {
  if (!fileExists(path)) throw InputError("file does not exist", {path, "", "a NumPy .npy file"});
  const std::string bytes = readFile(path);
  return parseNpy(bytes, path);
}

std::string encodeNpy(const NpyArray& array) {
  BV_CHECK_EQ(array.bytes.size(), array.elementCount() * npyItemSize(array.dtype));
  std::string dict =
      "{'descr': '" + descrFor(array.dtype) + "', 'fortran_order': False, 'shape': " + shapeText(array.shape) + ", }";
  // Pad with spaces and a final newline so that magic + version + length + header is a multiple of 64.
  auto padded = [&](std::size_t prefix) {
    std::string h = dict;
    const std::size_t total = prefix + h.size() + 1;
    h.append((64 - total % 64) % 64, ' ');
    h.push_back('\n');
    return h;
  };
  std::string header = padded(kMagicSize + 2 + 2);
  std::string out(kMagic, kMagicSize);
  if (header.size() <= 0xffff) {
    out.push_back('\x01');
    out.push_back('\x00');
    out.push_back(static_cast<char>(header.size() & 0xff));
    out.push_back(static_cast<char>((header.size() >> 8) & 0xff));
  } else {
    header = padded(kMagicSize + 2 + 4);
    out.push_back('\x02');
    out.push_back('\x00');
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((header.size() >> (8 * i)) & 0xff));
  }
  out += header;
  const std::size_t item = npyItemSize(array.dtype);
  const std::size_t dataAt = out.size();
  out.append(reinterpret_cast<const char*>(array.bytes.data()), array.bytes.size());
  if (!hostIsLittleEndian() && item > 1)
    for (std::size_t i = dataAt; i < out.size(); i += item) std::reverse(out.begin() + i, out.begin() + i + item);
  return out;
}

void writeNpy(const std::string& path, const NpyArray& array) {
  writeFileAtomic(path, encodeNpy(array));
}

}  // namespace bv::io
