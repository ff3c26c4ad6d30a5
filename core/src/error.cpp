#include "bv/core/error.h"

#include <cstdio>

namespace bv {

std::string formatError(const std::string& message, const ErrorContext& context) {
  std::string out;
  if (!context.file.empty()) {
    out += context.file;
    if (context.line >= 0) out += ":" + std::to_string(context.line);
    out += ": ";
  }
  if (!context.field.empty()) out += context.field + ": ";
  out += message;
  if (!context.expected.empty()) out += " (expected " + context.expected + ")";
  return out;
}

Error::Error(const std::string& message, ErrorContext context)
    : std::runtime_error(formatError(message, context)), message_(message), context_(std::move(context)) {}

}  // namespace bv

#include "bv/core/check.h"

namespace bv {

std::string formatNumber(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace bv

namespace bv::detail {

void checkFailed(const char* file, int line, const std::string& what) {
  throw CheckFailure(std::string(file) + ":" + std::to_string(line) + ": check failed: " + what);
}

}  // namespace bv::detail
