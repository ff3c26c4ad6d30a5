#include "bv/core/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace bv::log {
namespace {

spdlog::level::level_enum toSpdlog(Level level) {
  switch (level) {
    case Level::Debug:
      return spdlog::level::debug;
    case Level::Info:
      return spdlog::level::info;
    case Level::Warn:
      return spdlog::level::warn;
    case Level::Error:
      return spdlog::level::err;
    case Level::Off:
      return spdlog::level::off;
  }
  return spdlog::level::info;
}

}  // namespace

void init(Level level) {
  auto logger = spdlog::stderr_color_mt("batvision");
  logger->set_pattern("[%n] [%^%l%$] %v");
  spdlog::set_default_logger(logger);
  setLevel(level);
}

void setLevel(Level level) {
  spdlog::set_level(toSpdlog(level));
}

}  // namespace bv::log
