// Output files appear whole or not at all: every writer in io/ writes to a temporary name beside
// the destination and renames it into place only when writing succeeded.
#pragma once

#include <functional>
#include <string>
#include <string_view>

namespace stereoplanes::io {

/// Calls write(tmp_path), which must create tmp_path, then renames it to `path`. On any failure
/// (write throws, or the rename fails) the temporary file is removed and Error(kRuntime) or the
/// writer's own error is thrown; `path` is left as it was.
void WriteAtomically(const std::string& path, const std::function<void(const std::string&)>& write);
/// Writes bytes to `path` atomically.
void WriteFileAtomically(const std::string& path, std::string_view bytes);
/// Reads a whole file; throws Error(kBadInput) "<path>: cannot be read" when it cannot.
std::string ReadFile(const std::string& path);
/// The file name's extension in lower case, without the dot ("" when none).
std::string LowerExtension(const std::string& path);

}  // namespace stereoplanes::io
