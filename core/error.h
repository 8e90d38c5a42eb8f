// afb::Error and the AFB_CHECK family: validate at boundaries, carry the values involved.
#pragma once

#include <fmt/format.h>

#include <stdexcept>
#include <string>
#include <utility>

namespace afb {

// The one exception type afbench throws. main() turns it into a one-line message and exit 1.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// A run stopped on request (SIGTERM, SIGINT) after writing its checkpoint: main() prints it as
// one line and exits with kExitInterrupted, so a scheduler can tell it from a failure.
class Interrupted : public Error {
 public:
  using Error::Error;
};
inline constexpr int kExitInterrupted = 3;

// Throws afb::Error with a formatted message.
template <typename... Args>
[[noreturn]] void Fail(fmt::format_string<Args...> format, Args&&... args) {
  throw Error(fmt::format(format, std::forward<Args>(args)...));
}

// A broken invariant of afbench's own (a check with no message for the user): main() prints it
// as an internal error with exit 2 (callers that catch afb::Error still see it).
class InternalError : public Error {
 public:
  using Error::Error;
};

namespace detail {
// A check with a message is a user-facing validation: afb::Error carrying the message alone (no
// expression, no source location). Without one it is an invariant: InternalError.
[[noreturn]] void ThrowCheck(const char* expr, const char* file, int line, const std::string& msg);

template <typename A, typename B>
[[noreturn]] void ThrowCompare(const char* expr, const char* op, const char* file, int line,
                               const A& a, const B& b, const std::string& msg) {
  if (msg.empty()) ThrowCheck(expr, file, line, fmt::format("({} vs {})", a, b));
  throw Error(fmt::format("{}: {} is not {} {}", msg, a, op, b));
}

inline std::string OptionalMessage() { return {}; }
template <typename... Args>
std::string OptionalMessage(fmt::format_string<Args...> format, Args&&... args) {
  return fmt::format(format, std::forward<Args>(args)...);
}
}  // namespace detail

}  // namespace afb

// AFB_CHECK(cond, "fmt", args...): throws afb::Error naming the condition and location.
#define AFB_CHECK(cond, ...)                                                  \
  do {                                                                        \
    if (!(cond)) [[unlikely]]                                                 \
      ::afb::detail::ThrowCheck(#cond, __FILE__, __LINE__,                    \
                                ::afb::detail::OptionalMessage(__VA_ARGS__)); \
  } while (0)

// AFB_CHECK_EQ(a, b, ...) and friends: the message also carries both values.
#define AFB_CHECK_OP_(op, a, b, ...)                                                          \
  do {                                                                                        \
    const auto& afb_a_ = (a);                                                                 \
    const auto& afb_b_ = (b);                                                                 \
    if (!(afb_a_ op afb_b_)) [[unlikely]]                                                     \
      ::afb::detail::ThrowCompare(#a " " #op " " #b, #op, __FILE__, __LINE__, afb_a_, afb_b_, \
                                  ::afb::detail::OptionalMessage(__VA_ARGS__));               \
  } while (0)
#define AFB_CHECK_EQ(a, b, ...) AFB_CHECK_OP_(==, a, b __VA_OPT__(, ) __VA_ARGS__)
#define AFB_CHECK_NE(a, b, ...) AFB_CHECK_OP_(!=, a, b __VA_OPT__(, ) __VA_ARGS__)
#define AFB_CHECK_LT(a, b, ...) AFB_CHECK_OP_(<, a, b __VA_OPT__(, ) __VA_ARGS__)
#define AFB_CHECK_LE(a, b, ...) AFB_CHECK_OP_(<=, a, b __VA_OPT__(, ) __VA_ARGS__)
#define AFB_CHECK_GT(a, b, ...) AFB_CHECK_OP_(>, a, b __VA_OPT__(, ) __VA_ARGS__)
#define AFB_CHECK_GE(a, b, ...) AFB_CHECK_OP_(>=, a, b __VA_OPT__(, ) __VA_ARGS__)
