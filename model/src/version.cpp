#include "bv/model/version.h"

#include <torch/version.h>

namespace bv::model {

std::vector<DependencyVersion> dependencyVersions() {
  return {{"libtorch", TORCH_VERSION}};
}

}  // namespace bv::model
