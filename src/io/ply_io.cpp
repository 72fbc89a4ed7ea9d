#include "stereoplanes/io/ply_io.h"

#include <bit>
#include <cstring>
#include <sstream>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"

namespace stereoplanes::io {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the PLY writer assumes a little-endian host");

template <typename T>
void Put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

struct Property {
  std::string name;
  std::string type;        // scalar type, or list's item type
  std::string count_type;  // non-empty for list properties
};

int TypeSize(const std::string& path, const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  ThrowBadInput(path + ": unknown PLY property type '" + t + "'");
}

double GetBinary(const char* p, const std::string& t) {
  auto get = [p]<typename T>(T) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return static_cast<double>(v);
  };
  if (t == "char" || t == "int8") return get(std::int8_t{});
  if (t == "uchar" || t == "uint8") return get(std::uint8_t{});
  if (t == "short" || t == "int16") return get(std::int16_t{});
  if (t == "ushort" || t == "uint16") return get(std::uint16_t{});
  if (t == "int" || t == "int32") return get(std::int32_t{});
  if (t == "uint" || t == "uint32") return get(std::uint32_t{});
  if (t == "float" || t == "float32") return get(float{});
  return get(double{});
}

}  // namespace

void WritePly(const std::string& path, const PointCloud& c) {
  const std::size_t n = c.points.size();
  if (!c.colors.empty() && c.colors.size() != n) ThrowRuntime(path + ": colour count != points");
  if (!c.plane_ids.empty() && c.plane_ids.size() != n) ThrowRuntime(path + ": id count != points");
  for (const auto& f : c.faces) {
    if (f.size() < 3 || f.size() > 255) ThrowRuntime(path + ": a face needs 3..255 vertices");
    for (std::int32_t i : f) {
      if (i < 0 || static_cast<std::size_t>(i) >= n)
        ThrowRuntime(path + ": face index out of range");
    }
  }
  std::ostringstream h;
  h << "ply\nformat binary_little_endian 1.0\ncomment written by stereoplanes\n"
    << "element vertex " << n << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (!c.colors.empty()) h << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!c.plane_ids.empty()) h << "property int plane_id\n";
  if (!c.faces.empty()) {
    h << "element face " << c.faces.size() << "\nproperty list uchar int vertex_indices\n";
  }
  h << "end_header\n";
  std::string out = h.str();
  out.reserve(out.size() + n * 19 + c.faces.size() * 17);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) Put(out, c.points[i][k]);
    if (!c.colors.empty()) {
      for (int k = 0; k < 3; ++k) Put(out, c.colors[i][k]);
    }
    if (!c.plane_ids.empty()) Put(out, c.plane_ids[i]);
  }
  for (const auto& f : c.faces) {
    Put(out, static_cast<std::uint8_t>(f.size()));
    for (std::int32_t i : f) Put(out, i);
  }
  WriteFileAtomically(path, out);
}

PointCloud ReadPly(const std::string& path) {
  const std::string bytes = ReadFile(path);
  const auto end = bytes.find("end_header");
  if (bytes.rfind("ply", 0) != 0 || end == std::string::npos) {
    ThrowBadInput(path + ": not a PLY file");
  }
  std::size_t body = bytes.find('\n', end);
  if (body == std::string::npos) ThrowBadInput(path + ": truncated PLY header");
  ++body;
  std::istringstream h(bytes.substr(0, end));
  std::string line, format;
  struct Element {
    std::string name;
    std::size_t count = 0;
    std::vector<Property> props;
  };
  std::vector<Element> elements;
  while (std::getline(h, line)) {
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (kw == "format") {
      ls >> format;
    } else if (kw == "element") {
      Element e;
      ls >> e.name >> e.count;
      if (!ls) ThrowBadInput(path + ": malformed PLY element line");
      elements.push_back(e);
    } else if (kw == "property") {
      if (elements.empty()) ThrowBadInput(path + ": PLY property before any element");
      Property p;
      std::string t;
      ls >> t;
      if (t == "list") {
        ls >> p.count_type >> p.type >> p.name;
      } else {
        p.type = t;
        ls >> p.name;
      }
      if (!ls) ThrowBadInput(path + ": malformed PLY property line");
      elements.back().props.push_back(p);
    }
  }
  const bool binary = format == "binary_little_endian";
  if (!binary && format != "ascii") {
    ThrowBadInput(path + ": PLY format '" + format +
                  "' is not supported (binary_little_endian "
                  "or ascii)");
  }
  PointCloud cloud;
  std::size_t pos = body;
  std::istringstream ascii(binary ? std::string() : bytes.substr(body));
  auto read_value = [&](const std::string& type) -> double {
    if (binary) {
      const int sz = TypeSize(path, type);
      if (pos + sz > bytes.size()) ThrowBadInput(path + ": truncated PLY body");
      const double v = GetBinary(bytes.data() + pos, type);
      pos += sz;
      return v;
    }
    double v;
    if (!(ascii >> v)) ThrowBadInput(path + ": truncated PLY body");
    return v;
  };
  for (const Element& e : elements) {
    const bool vertex = e.name == "vertex";
    const bool face = e.name == "face";
    bool has_color = false, has_id = false;
    for (const Property& p : e.props) {
      has_color |= p.name == "red";
      has_id |= p.name == "plane_id";
    }
    if (e.count > bytes.size()) ThrowBadInput(path + ": PLY element count exceeds the file size");
    for (std::size_t i = 0; i < e.count; ++i) {
      Eigen::Vector3f pt = Eigen::Vector3f::Zero();
      std::array<std::uint8_t, 3> col{0, 0, 0};
      std::int32_t id = -1;
      for (const Property& p : e.props) {
        if (!p.count_type.empty()) {
          const double cnt = read_value(p.count_type);
          if (cnt < 0 || cnt > 1e6) ThrowBadInput(path + ": bad PLY list length");
          std::vector<std::int32_t> idx;
          for (int k = 0; k < static_cast<int>(cnt); ++k) {
            idx.push_back(static_cast<std::int32_t>(read_value(p.type)));
          }
          if (face && p.name == "vertex_indices") cloud.faces.push_back(std::move(idx));
          continue;
        }
        const double v = read_value(p.type);
        if (!vertex) continue;
        if (p.name == "x") pt.x() = static_cast<float>(v);
        if (p.name == "y") pt.y() = static_cast<float>(v);
        if (p.name == "z") pt.z() = static_cast<float>(v);
        if (p.name == "red") col[0] = static_cast<std::uint8_t>(v);
        if (p.name == "green") col[1] = static_cast<std::uint8_t>(v);
        if (p.name == "blue") col[2] = static_cast<std::uint8_t>(v);
        if (p.name == "plane_id") id = static_cast<std::int32_t>(v);
      }
      if (vertex) {
        cloud.points.push_back(pt);
        if (has_color) cloud.colors.push_back(col);
        if (has_id) cloud.plane_ids.push_back(id);
      }
    }
  }
  return cloud;
}

}  // namespace stereoplanes::io
