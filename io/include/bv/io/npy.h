#pragma once
// NumPy .npy files: the depth maps and per-ear audio of the BatVision datasets.
//
// Reading accepts every simple dtype NumPy writes (bool, int8..int64, uint8..uint64, float16,
// float32, float64), any byte order ('<', '>', '|', '='), C or Fortran order and format versions
// 1.0, 2.0 and 3.0, including the Python 2 style "720L" shape entries of old files. The array is
// returned in the host's byte order and in C (row-major) order whatever the file used. A missing,
// truncated or malformed file (bad magic, unknown version, a header that is not the dict NumPy
// writes, an unsupported dtype such as a structured one, data shorter or longer than the shape
// announces) throws bv::InputError naming the file and what is wrong.
//
// Writing produces what numpy.save writes: version 1.0 (2.0 when the header does not fit in
// 65 535 bytes), little-endian, C order, the header padded so that the data start on a 64-byte
// boundary; the file is written to a temporary name and renamed (bv::AtomicFile).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace bv::io {

enum class NpyDtype { Bool, Int8, Int16, Int32, Int64, UInt8, UInt16, UInt32, UInt64, Float16, Float32, Float64 };

// Bytes per element.
std::size_t npyItemSize(NpyDtype dtype);
// NumPy's name ("uint16", "float32", ...), for messages.
const char* npyDtypeName(NpyDtype dtype);

// The dtype that stores T (bool, the fixed-width integers, float, double).
template <typename T>
constexpr NpyDtype npyDtypeOf() {
  if constexpr (std::is_same_v<T, bool>)
    return NpyDtype::Bool;
  else if constexpr (std::is_same_v<T, std::int8_t>)
    return NpyDtype::Int8;
  else if constexpr (std::is_same_v<T, std::int16_t>)
    return NpyDtype::Int16;
  else if constexpr (std::is_same_v<T, std::int32_t>)
    return NpyDtype::Int32;
  else if constexpr (std::is_same_v<T, std::int64_t>)
    return NpyDtype::Int64;
  else if constexpr (std::is_same_v<T, std::uint8_t>)
    return NpyDtype::UInt8;
  else if constexpr (std::is_same_v<T, std::uint16_t>)
    return NpyDtype::UInt16;
  else if constexpr (std::is_same_v<T, std::uint32_t>)
    return NpyDtype::UInt32;
  else if constexpr (std::is_same_v<T, std::uint64_t>)
    return NpyDtype::UInt64;
  else if constexpr (std::is_same_v<T, float>)
    return NpyDtype::Float32;
  else {
    static_assert(std::is_same_v<T, double>, "no .npy dtype for this type");
    return NpyDtype::Float64;
  }
}

// An n-dimensional array in host byte order and C order.
struct NpyArray {
  NpyDtype dtype = NpyDtype::Float32;
  std::vector<std::size_t> shape;    // empty: a 0-d array (one element)
  std::vector<unsigned char> bytes;  // elementCount() * npyItemSize(dtype) bytes

  std::size_t elementCount() const;
  // Every element converted (bool: 0 / 1; float16 widened exactly; 64-bit integers rounded to
  // the nearest double / float).
  std::vector<double> toDouble() const;
  std::vector<float> toFloat() const;
  // Typed access; BV_CHECK-fails when T does not match dtype (float16 has no C++ type: use toFloat()).
  template <typename T>
  const T* data() const;
};

// Reads a .npy file; `path` is used in messages.
NpyArray readNpy(const std::string& path);
// Parses the bytes of a .npy file; `sourceName` stands in for the file name in messages.
NpyArray parseNpy(std::string_view bytes, const std::string& sourceName);

// The bytes numpy.save would write for `array` (little-endian, C order).
std::string encodeNpy(const NpyArray& array);
void writeNpy(const std::string& path, const NpyArray& array);

// Convenience: `data` holds product(shape) elements in C order.
template <typename T>
void writeNpy(const std::string& path, const std::vector<std::size_t>& shape, const std::vector<T>& data);

// ---- implementation details of the templates ----
namespace detail {
void checkNpyAccess(const NpyArray& array, NpyDtype wanted);
NpyArray makeNpyArray(NpyDtype dtype, const std::vector<std::size_t>& shape, const void* data, std::size_t count);
}  // namespace detail

template <typename T>
const T* NpyArray::data() const {
  detail::checkNpyAccess(*this, npyDtypeOf<T>());
  return reinterpret_cast<const T*>(bytes.data());
}

template <typename T>
void writeNpy(const std::string& path, const std::vector<std::size_t>& shape, const std::vector<T>& data) {
  static_assert(!std::is_same_v<T, bool>, "std::vector<bool> is packed: build an NpyArray of uint8 0/1 bytes");
  writeNpy(path, detail::makeNpyArray(npyDtypeOf<T>(), shape, data.data(), data.size()));
}

}  // namespace bv::io
