#pragma once
// The tiny dataset the model tests share: 24 samples of three small offices, one scene per split
// (8 samples each), made with the fast test config.
#include <string>

#include "bv/dataset/generator.h"

#include "../dataset/fast_config.h"

namespace bv::model::testing {

inline void makeTinyOffices(const std::string& dir) {
  dataset::GeneratorOptions o;
  o.scenes = {"preset:office?seed=1", "preset:office?seed=2", "preset:office?seed=3"};
  o.samples = 24;
  o.splits = {0.34, 0.33, 0.33};
  o.threads = 2;
  o.configText = bv::testing::kFastConfig;
  dataset::generateShard(o, dir, {});
  dataset::mergeDataset(dir);
}

}  // namespace bv::model::testing
