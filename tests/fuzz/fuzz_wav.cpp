// libFuzzer target: the WAV reader (libsndfile behind batvision's checks).
#include "bv/sim/audio.h"

#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return bv::fuzz::guarded([&] { (void)bv::sim::readWav(bv::fuzz::writeInput(data, size, ".wav"), 0, 0); });
}
