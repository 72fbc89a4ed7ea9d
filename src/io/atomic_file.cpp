#include "stereoplanes/io/atomic_file.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "stereoplanes/core/error.h"

namespace stereoplanes::io {
namespace fs = std::filesystem;

namespace {

std::string TempNameFor(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  const fs::path p(path);
  std::ostringstream s;
  // Keep the extension last: OpenCV's writers choose the format from it.
  std::string hidden_stem(1, '.');
  hidden_stem.append(p.stem().string());
  s << (p.parent_path() / hidden_stem).string() << ".tmp" << ::getpid() << "_" << counter++
    << p.extension().string();
  return s.str();
}

}  // namespace

void WriteAtomically(const std::string& path,
                     const std::function<void(const std::string&)>& write) {
  const std::string tmp = TempNameFor(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    ThrowRuntime(path + ": cannot be written (" + ec.message() + ")");
  }
}

void WriteFileAtomically(const std::string& path, std::string_view bytes) {
  WriteAtomically(path, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) ThrowRuntime(path + ": cannot be created (" + std::strerror(errno) + ")");
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.flush();
    if (!f) ThrowRuntime(path + ": write failed (" + std::strerror(errno) + ")");
  });
}

std::string ReadFile(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) ThrowBadInput(path + ": no such file");
  if (fs::is_directory(path, ec)) ThrowBadInput(path + ": is a directory, not a file");
  std::ifstream f(path, std::ios::binary);
  if (!f) ThrowBadInput(path + ": cannot be read (" + std::strerror(errno) + ")");
  std::ostringstream s;
  s << f.rdbuf();
  if (f.bad()) ThrowBadInput(path + ": read failed");
  return s.str();
}

std::string LowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace stereoplanes::io
