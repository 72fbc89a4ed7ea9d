#include "stereoplanes/core/error.h"

#include <cstdio>
#include <cstdlib>

namespace stereoplanes::internal {

void CheckFailed(const char* expr, const char* file, int line) {
  std::fprintf(stderr, "stereoplanes: internal check failed: %s at %s:%d\n", expr, file, line);
  std::abort();
}

}  // namespace stereoplanes::internal
