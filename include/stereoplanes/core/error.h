// The one error model of stereoplanes (docs/ARCHITECTURE.md, "Errors").
//
// - Bad input data or bad options at the API boundary: throw stereoplanes::Error with a kind and a
//   one-line message naming the input or field, its value and the rule it broke.
// - Broken internal invariants: SP_CHECK aborts (a programmer's error, never the user's).
// - Degenerate but legal outcomes (too few matches, a region that fits no plane) are fields of a
//   result struct, never exceptions.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace stereoplanes {

enum class ErrorKind {
  kInvalidArgument,  ///< an option or flag value is out of its valid range (CLI exit code 2)
  kBadInput,         ///< an input file or data is missing, unreadable or inconsistent (exit 3)
  kRuntime,          ///< the computation could not be carried out (exit 1)
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const { return kind_; }

 private:
  ErrorKind kind_;
};

[[noreturn]] inline void ThrowInvalidArgument(const std::string& message) {
  throw Error(ErrorKind::kInvalidArgument, message);
}
[[noreturn]] inline void ThrowBadInput(const std::string& message) {
  throw Error(ErrorKind::kBadInput, message);
}
[[noreturn]] inline void ThrowRuntime(const std::string& message) {
  throw Error(ErrorKind::kRuntime, message);
}

/// Validates one option: when `ok` is false throws kInvalidArgument with
/// "<field> = <value>: <rule>", e.g. "SynthOptions.width = 3: must be in [16, 16384]".
template <typename T>
void CheckOption(bool ok, const char* field, const T& value, const char* rule) {
  if (ok) return;
  std::ostringstream s;
  s << field << " = " << value << ": " << rule;
  ThrowInvalidArgument(s.str());
}

namespace internal {
[[noreturn]] void CheckFailed(const char* expr, const char* file, int line);
}  // namespace internal

}  // namespace stereoplanes

/// Aborts with file and line when an internal invariant is broken.
#define SP_CHECK(expr) \
  ((expr) ? static_cast<void>(0) : ::stereoplanes::internal::CheckFailed(#expr, __FILE__, __LINE__))
