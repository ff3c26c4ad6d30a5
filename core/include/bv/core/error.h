#pragma once
// Two error channels (STYLE.md):
//  - bv::InputError and its kin: bad input from a user (a file, a field, a flag). Carries where
//    the problem is and what was expected; main() prints what() once and exits non-zero.
//  - bv::CheckFailure (see check.h): a broken invariant inside batvision, i.e. a bug.
#include <stdexcept>
#include <string>
#include <utility>

namespace bv {

// Where a piece of input came from. Every part is optional; what() joins those that are set:
// "<file>:<line>: <field>: <message> (expected <expected>)".
struct ErrorContext {
  ErrorContext() = default;
  ErrorContext(std::string file_, std::string field_ = "", std::string expected_ = "", long line_ = -1)
      : file(std::move(file_)), field(std::move(field_)), expected(std::move(expected_)), line(line_) {}

  std::string file;
  std::string field;     // config key path ("rig.head_height_m"), CSV column, SOFA variable ...
  std::string expected;  // "a number", "one of office|hallway", "2 channels" ...
  long line = -1;        // 1-based line or row; -1 when not meaningful
};

class Error : public std::runtime_error {
 public:
  Error(const std::string& message, ErrorContext context);
  explicit Error(const std::string& message) : Error(message, {}) {}

  const std::string& message() const { return message_; }
  const ErrorContext& context() const { return context_; }

 private:
  std::string message_;
  ErrorContext context_;
};

// Bad user input: a file that is missing, truncated or malformed, a value out of range.
class InputError : public Error {
 public:
  using Error::Error;
};

// A configuration file or flag that names an unknown key or has a value of the wrong type.
class ConfigError : public InputError {
 public:
  using InputError::InputError;
};

// A system call that failed (open, rename, write): the OS error text is part of the message.
class IoError : public Error {
 public:
  using Error::Error;
};

// Formats context + message the way every batvision error reads.
std::string formatError(const std::string& message, const ErrorContext& context);
// A number as messages print it: "%.6g" (1e+300, 0.25, 2048).
std::string formatNumber(double v);

}  // namespace bv
