#include "bv/sim/defaults.h"

#include "shipped_config.h"

namespace bv::sim {

const std::string& shippedCalibratedConfig() {
  static const std::string text = detail::kShippedConfigJson;
  return text;
}

}  // namespace bv::sim
