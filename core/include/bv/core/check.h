#pragma once
// Invariant checks that stay on in release builds and print the operands:
//   BV_CHECK_LT(index, size) -> "sim/src/trace.cpp:42: check failed: index < size (7 vs 5)"
// They are for bugs, not for user input: bad input throws bv::InputError with context instead.
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace bv {

class CheckFailure : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace detail {
[[noreturn]] void checkFailed(const char* file, int line, const std::string& what);

template <typename A, typename B>
[[noreturn]] void checkOpFailed(const char* file, int line, const char* expr, const A& a, const B& b) {
  std::ostringstream os;
  os.precision(17);
  os << expr << " (" << a << " vs " << b << ")";
  checkFailed(file, line, os.str());
}
}  // namespace detail
}  // namespace bv

#define BV_CHECK(cond)                                                 \
  do {                                                                 \
    if (!(cond)) ::bv::detail::checkFailed(__FILE__, __LINE__, #cond); \
  } while (false)

#define BV_CHECK_MSG(cond, msg)                                                                    \
  do {                                                                                             \
    if (!(cond)) ::bv::detail::checkFailed(__FILE__, __LINE__, std::string(#cond) + ": " + (msg)); \
  } while (false)

#define BV_CHECK_OP_(a, b, op)                                                                      \
  do {                                                                                              \
    const auto& bv_check_a_ = (a);                                                                  \
    const auto& bv_check_b_ = (b);                                                                  \
    if (!(bv_check_a_ op bv_check_b_))                                                              \
      ::bv::detail::checkOpFailed(__FILE__, __LINE__, #a " " #op " " #b, bv_check_a_, bv_check_b_); \
  } while (false)

#define BV_CHECK_EQ(a, b) BV_CHECK_OP_(a, b, ==)
#define BV_CHECK_NE(a, b) BV_CHECK_OP_(a, b, !=)
#define BV_CHECK_LT(a, b) BV_CHECK_OP_(a, b, <)
#define BV_CHECK_LE(a, b) BV_CHECK_OP_(a, b, <=)
#define BV_CHECK_GT(a, b) BV_CHECK_OP_(a, b, >)
#define BV_CHECK_GE(a, b) BV_CHECK_OP_(a, b, >=)
// |a - b| <= tol
#define BV_CHECK_NEAR(a, b, tol)                                                                               \
  do {                                                                                                         \
    const double bv_check_a_ = (a), bv_check_b_ = (b), bv_check_t_ = (tol);                                    \
    if (!(std::abs(bv_check_a_ - bv_check_b_) <= bv_check_t_))                                                 \
      ::bv::detail::checkOpFailed(__FILE__, __LINE__, "|" #a " - " #b "| <= " #tol, bv_check_a_, bv_check_b_); \
  } while (false)
