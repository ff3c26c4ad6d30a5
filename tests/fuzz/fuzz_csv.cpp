// libFuzzer target: the CSV parser (dataset split files).
#include "bv/io/csv.h"

#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return bv::fuzz::guarded([&] {
    const bv::io::CsvTable t =
        bv::io::CsvTable::parse(std::string(reinterpret_cast<const char*>(data), size), "fuzz.csv");
    for (std::size_t r = 0; r < t.rowCount(); ++r) (void)t.line(r);
  });
}
