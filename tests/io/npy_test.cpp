#include "bv/io/npy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "bv/core/error.h"

#include "../temp_dir.h"

namespace bv::io {
namespace {

// A .npy file built byte by byte from the format specification (independent of encodeNpy).
std::string npyFile(int major, const std::string& dict, const std::string& data, int minor = 0) {
  std::string out = "\x93NUMPY";
  out.push_back(static_cast<char>(major));
  out.push_back(static_cast<char>(minor));
  const std::size_t lengthBytes = major == 1 ? 2 : 4;
  std::string header = dict;
  const std::size_t total = 8 + lengthBytes + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  for (std::size_t i = 0; i < lengthBytes; ++i) out.push_back(static_cast<char>((header.size() >> (8 * i)) & 0xff));
  return out + header + data;
}

std::string dictFor(const std::string& descr, const std::string& shape, bool fortran = false) {
  return "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") + ", 'shape': " + shape + ", }";
}

template <typename T>
std::string rawBytes(const std::vector<T>& values, bool bigEndian) {
  std::string out;
  for (T v : values) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the test host is little-endian (x86-64, aarch64)
    if (bigEndian) std::reverse(b, b + sizeof(T));
    out.append(b, sizeof(T));
  }
  return out;
}

template <typename T>
void expectDtypeRoundTrip(const std::string& code, NpyDtype dtype, const std::vector<T>& values) {
  for (bool big : {false, true}) {
    const std::string descr = (sizeof(T) == 1 ? std::string("|") : std::string(big ? ">" : "<")) + code;
    const std::string shape = "(" + std::to_string(values.size()) + ",)";
    const NpyArray a = parseNpy(npyFile(1, dictFor(descr, shape), rawBytes(values, big)), "test.npy");
    EXPECT_EQ(a.dtype, dtype) << descr;
    ASSERT_EQ(a.shape, std::vector<std::size_t>{values.size()}) << descr;
    const T* p = a.data<T>();
    for (std::size_t i = 0; i < values.size(); ++i) EXPECT_EQ(p[i], values[i]) << descr << " element " << i;
    const std::vector<double> d = a.toDouble();
    for (std::size_t i = 0; i < values.size(); ++i) EXPECT_EQ(d[i], static_cast<double>(values[i])) << descr;
  }
}

TEST(Npy, ReadsEveryIntegerAndFloatDtypeInBothByteOrders) {
  expectDtypeRoundTrip<std::int8_t>("i1", NpyDtype::Int8, {-128, -1, 0, 127});
  expectDtypeRoundTrip<std::uint8_t>("u1", NpyDtype::UInt8, {0, 1, 200, 255});
  expectDtypeRoundTrip<std::int16_t>("i2", NpyDtype::Int16, {-32768, -2, 300, 32767});
  expectDtypeRoundTrip<std::uint16_t>("u2", NpyDtype::UInt16, {0, 1029, 15711, 65535});
  expectDtypeRoundTrip<std::int32_t>("i4", NpyDtype::Int32,
                                     {std::numeric_limits<std::int32_t>::min(), -7, 0, 123456789});
  expectDtypeRoundTrip<std::uint32_t>("u4", NpyDtype::UInt32, {0, 4000000000u, 17});
  expectDtypeRoundTrip<std::int64_t>("i8", NpyDtype::Int64, {-(std::int64_t{1} << 40), -1, 1 << 30});
  expectDtypeRoundTrip<std::uint64_t>("u8", NpyDtype::UInt64, {0, std::uint64_t{1} << 52, 3});
  expectDtypeRoundTrip<float>("f4", NpyDtype::Float32, {1.5f, -2.25f, 1e-30f, 3.4e38f});
  expectDtypeRoundTrip<double>("f8", NpyDtype::Float64, {1.0 / 3.0, -1e300, 5e-324});
}

TEST(Npy, ReadsBoolAndFloat16) {
  const NpyArray b = parseNpy(npyFile(1, dictFor("|b1", "(4,)"), std::string("\x00\x01\x01\x00", 4)), "b.npy");
  EXPECT_EQ(b.dtype, NpyDtype::Bool);
  EXPECT_EQ(b.toFloat(), (std::vector<float>{0, 1, 1, 0}));

  // IEEE half: 1.0 = 0x3c00, -2.0 = 0xc000, 0.5 = 0x3800, +inf = 0x7c00, smallest subnormal 2^-24,
  // 65504 = 0x7bff (largest finite).
  const std::vector<std::uint16_t> halves = {0x3c00, 0xc000, 0x3800, 0x7c00, 0x0001, 0x7bff};
  for (bool big : {false, true}) {
    const NpyArray h = parseNpy(npyFile(1, dictFor(big ? ">f2" : "<f2", "(6,)"), rawBytes(halves, big)), "h.npy");
    EXPECT_EQ(h.dtype, NpyDtype::Float16);
    const std::vector<float> f = h.toFloat();
    EXPECT_EQ(f[0], 1.0f);
    EXPECT_EQ(f[1], -2.0f);
    EXPECT_EQ(f[2], 0.5f);
    EXPECT_TRUE(std::isinf(f[3]) && f[3] > 0);
    EXPECT_EQ(f[4], std::ldexp(1.0f, -24));
    EXPECT_EQ(f[5], 65504.0f);
  }
  const std::vector<std::uint16_t> nan = {0x7e00};
  EXPECT_TRUE(std::isnan(parseNpy(npyFile(1, dictFor("<f2", "(1,)"), rawBytes(nan, false)), "n.npy").toFloat()[0]));
}

TEST(Npy, FortranOrderIsReturnedInCOrder) {
  // a[i][j] = 10 i + j, shape (2, 3), stored column by column.
  const std::vector<float> fortran = {0, 10, 1, 11, 2, 12};
  for (bool big : {false, true}) {
    const NpyArray a =
        parseNpy(npyFile(1, dictFor(big ? ">f4" : "<f4", "(2, 3)", true), rawBytes(fortran, big)), "f.npy");
    EXPECT_EQ(a.shape, (std::vector<std::size_t>{2, 3}));
    EXPECT_EQ(a.toFloat(), (std::vector<float>{0, 1, 2, 10, 11, 12}));
  }
  // Rank 3: a[i][j][k] = 100 i + 10 j + k, shape (2, 3, 4); Fortran offset i + 2 j + 6 k.
  std::vector<std::int32_t> f3(24);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 4; ++k) f3[i + 2 * j + 6 * k] = 100 * i + 10 * j + k;
  const NpyArray a3 = parseNpy(npyFile(1, dictFor("<i4", "(2, 3, 4)", true), rawBytes(f3, false)), "f3.npy");
  const std::int32_t* p = a3.data<std::int32_t>();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 4; ++k) EXPECT_EQ(p[(i * 3 + j) * 4 + k], 100 * i + 10 * j + k);
}

TEST(Npy, ReadsFormatVersions1To3AndOldStyleHeaders) {
  const std::vector<std::uint16_t> v = {7, 8, 9, 10, 11, 12};
  for (int major : {1, 2, 3}) {
    const NpyArray a = parseNpy(npyFile(major, dictFor("<u2", "(3, 2)"), rawBytes(v, false)), "v.npy");
    EXPECT_EQ(a.shape, (std::vector<std::size_t>{3, 2})) << major;
    EXPECT_EQ(a.toDouble(), (std::vector<double>{7, 8, 9, 10, 11, 12})) << major;
  }
  // Python 2's numpy wrote long literals, double quotes and no trailing comma are valid too.
  const NpyArray old = parseNpy(
      npyFile(1, "{\"descr\":\"<u2\",\"fortran_order\":False,\"shape\":(3L, 2L)}", rawBytes(v, false)), "old.npy");
  EXPECT_EQ(old.shape, (std::vector<std::size_t>{3, 2}));
  // Key order is free.
  const NpyArray reordered =
      parseNpy(npyFile(1, "{'shape': (6,), 'fortran_order': False, 'descr': '<u2'}", rawBytes(v, false)), "r.npy");
  EXPECT_EQ(reordered.elementCount(), 6u);
  // A 0-d array holds one element; a zero-size array none.
  const NpyArray scalar =
      parseNpy(npyFile(1, dictFor("<f8", "()"), rawBytes(std::vector<double>{2.5}, false)), "s.npy");
  EXPECT_TRUE(scalar.shape.empty());
  EXPECT_EQ(scalar.toDouble(), std::vector<double>{2.5});
  const NpyArray empty = parseNpy(npyFile(1, dictFor("<f4", "(0, 4)"), ""), "e.npy");
  EXPECT_EQ(empty.elementCount(), 0u);
}

void expectInputError(const std::string& bytes, const std::string& needle) {
  try {
    parseNpy(bytes, "bad.npy");
    ADD_FAILURE() << "no error; expected one mentioning '" << needle << "'";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.npy"), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

TEST(Npy, MalformedFilesGiveClearErrors) {
  const std::string data = rawBytes(std::vector<float>{1, 2, 3, 4}, false);
  const std::string good = npyFile(1, dictFor("<f4", "(2, 2)"), data);
  ASSERT_EQ(parseNpy(good, "good.npy").elementCount(), 4u);

  expectInputError("", "magic");
  expectInputError("PK\x03\x04 not numpy at all", "magic");
  expectInputError(std::string("\x93NUMPY", 6), "version");
  expectInputError(npyFile(1, dictFor("<f4", "(2, 2)"), data, 1), "version 1.1");
  expectInputError(npyFile(4, dictFor("<f4", "(2, 2)"), data), "version 4.0");
  expectInputError(good.substr(0, 9), "header length");
  expectInputError(good.substr(0, 40), "truncated .npy header");
  expectInputError(good.substr(0, good.size() - 1), "truncated .npy data");
  expectInputError(good + "xx", "2 bytes follow the data");
  expectInputError(npyFile(1, "{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (2,), }", data),
                   "structured");
  expectInputError(npyFile(1, "{'descr': '<f4', 'fortran_order': False}", data), "lacks 'shape'");
  expectInputError(npyFile(1, "{'descr': '<f4', 'shape': (4,)}", data), "lacks 'fortran_order'");
  expectInputError(npyFile(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (4,), 'extra': 1}", data),
                   "unexpected key 'extra'");
  expectInputError(npyFile(1, "{'descr': '<f4', 'fortran_order': false, 'shape': (4,)}", data), "True or False");
  expectInputError(npyFile(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (4, -1)}", data), "non-negative");
  expectInputError(npyFile(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (4,)", data), "expected");
  expectInputError(npyFile(1, "['descr', '<f4']", data), "expected '{'");
  expectInputError(npyFile(1, dictFor("|i4", "(4,)"), data), "'|'");
  expectInputError(npyFile(1, dictFor("<c8", "(2,)"), data), "unsupported .npy dtype '<c8'");
  expectInputError(npyFile(1, dictFor("<U3", "(1,)"), data), "unsupported .npy dtype");
  expectInputError(npyFile(1, dictFor("<f4", "(99999999999, 99999999999, 99999999999)"), data), "too large");
}

TEST(Npy, FileErrorsNameTheFile) {
  testing::TempDir dir;
  const std::string missing = dir.file("missing.npy");
  try {
    readNpy(missing);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  const std::string truncated = dir.file("truncated.npy");
  {
    const std::string bytes = npyFile(1, dictFor("<u2", "(720, 1280)"), std::string(1000, '\0'));
    std::ofstream(truncated, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  try {
    readNpy(truncated);
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(truncated), std::string::npos) << what;
    EXPECT_NE(what.find("needs 1843200 bytes, the file holds 1000"), std::string::npos) << what;
  }
}

TEST(Npy, WriterProducesAlignedVersion1FilesThatReadBack) {
  testing::TempDir dir;
  const std::vector<std::uint16_t> mm = {0, 1029, 15711, 65535, 1, 2};
  writeNpy(dir.file("d.npy"), {2, 3}, mm);
  const NpyArray back = readNpy(dir.file("d.npy"));
  EXPECT_EQ(back.dtype, NpyDtype::UInt16);
  EXPECT_EQ(back.shape, (std::vector<std::size_t>{2, 3}));
  EXPECT_TRUE(std::equal(mm.begin(), mm.end(), back.data<std::uint16_t>()));

  const std::vector<float> values = {1.5f, std::nanf(""), std::numeric_limits<float>::infinity(), -0.0f};
  const std::string bytes = encodeNpy(detail::makeNpyArray(NpyDtype::Float32, {4}, values.data(), values.size()));
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  const std::size_t headerLength = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  EXPECT_EQ((10 + headerLength) % 64, 0u);
  EXPECT_EQ(bytes[10 + headerLength - 1], '\n');
  EXPECT_EQ(bytes.substr(10, 57), "{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }");
  EXPECT_EQ(bytes.size(), 10 + headerLength + 16);
  const std::vector<float> f = parseNpy(bytes, "f.npy").toFloat();
  EXPECT_EQ(f[0], 1.5f);
  EXPECT_TRUE(std::isnan(f[1]));
  EXPECT_TRUE(std::isinf(f[2]));
  EXPECT_TRUE(std::signbit(f[3]));
}

TEST(Npy, ReadsTheRealBatVisionV2DepthHeader) {
  const std::string path = std::string(BV_REAL_SAMPLE_DIR) + "/depth_47.npy";
  std::ifstream probe(path);
  if (!probe) FAIL() << "the real BatVision V2 sample the repo ships is missing: " << path;
  const NpyArray a = readNpy(path);
  EXPECT_EQ(a.dtype, NpyDtype::UInt16);
  EXPECT_EQ(a.shape, (std::vector<std::size_t>{720, 1280}));
}

}  // namespace
}  // namespace bv::io
