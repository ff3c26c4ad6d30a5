// libFuzzer target: the .npy parser (depth maps of the BatVision datasets).
#include "bv/io/npy.h"

#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return bv::fuzz::guarded([&] {
    const bv::io::NpyArray a =
        bv::io::parseNpy(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.npy");
    (void)a;
  });
}
