#include "bv/core/version.h"

namespace bv {

std::string versionString() {
  return BV_VERSION_STRING;
}

}  // namespace bv
