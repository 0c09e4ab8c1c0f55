#include "io/control_points.h"

#include <zlib.h>

#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <string_view>

#include "io/messages.h"
#include "io/text_util.h"

namespace skinfit {

namespace {

constexpr int kMaxDepth = 128;

std::string Printable(std::string_view s) { return PrintableText(s, 80); }

// Adds the polygons of FBX's PolygonVertexIndex (the last corner of each
// polygon stored as -(index + 1)) to *m; errors say `where`.
Status AddFbxPolygons(const std::vector<int64_t>& pvi, const std::string& where, ControlPointMesh* m) {
  const int64_t n = m->point_count();
  int size = 0;
  m->corners.reserve(pvi.size());
  for (size_t i = 0; i < pvi.size(); ++i) {
    int64_t v = pvi[i];
    const bool last = v < 0;
    if (last) v = -v - 1;
    if (v >= n) {
      return Status::BadInput(where + ": PolygonVertexIndex " + std::to_string(i) + " is control point " +
                              std::to_string(v) + " of " + std::to_string(n));
    }
    m->corners.push_back(static_cast<int>(v));
    ++size;
    if (last) {
      m->polygon_sizes.push_back(size);
      size = 0;
    }
  }
  if (size > 0) m->polygon_sizes.push_back(size);  // an unclosed last polygon, as assimp reads it
  return Status::Ok();
}

// The geometries an FBX parser (binary or ASCII) finds: Open() at each
// Geometry (or 6.x Model) record, Store() for its arrays.
struct FbxGeometries {
  std::vector<ControlPointMesh>* out = nullptr;
  int current = -1;  // the open geometry's mesh in *out, once it has an array
  std::string label;  // the open geometry's name

  // The name as the file spells it: "Name\0\1Geometry" (7.x binary),
  // "Geometry::Name" (ASCII) or "Model::Name" (6.x).
  void Open(std::string name) {
    const size_t sep = name.find(std::string("\0\1", 2));
    if (sep != std::string::npos) name.resize(sep);
    const size_t colons = name.find("::");
    label = colons == std::string::npos ? name : name.substr(colons + 2);
    current = -1;
  }

  // The open geometry's `array` ("Vertices" or "PolygonVertexIndex"); errors
  // say `where` (the file, the geometry and the array).
  Status Store(const std::string& array, std::vector<double>* values, const std::string& where) {
    if (current < 0) {
      out->emplace_back();
      out->back().name = label;
      current = static_cast<int>(out->size()) - 1;
    }
    ControlPointMesh& m = (*out)[current];
    if (array == "Vertices") {
      if (values->size() % 3) {
        return Status::BadInput(where + ": " + std::to_string(values->size()) + " numbers, not x y z triples");
      }
      m.points = std::move(*values);
      values->clear();
      return Status::Ok();
    }
    std::vector<int64_t> pvi(values->size());
    for (size_t i = 0; i < values->size(); ++i) {
      const double v = (*values)[i];
      if (v != std::floor(v) || std::abs(v) > 2147483647.0) {
        return Status::BadInput(where + ": entry " + std::to_string(i) + " is not an index");
      }
      pvi[i] = static_cast<int64_t>(v);
    }
    values->clear();
    if (m.points.empty() && !pvi.empty()) return Status::BadInput(where + ": comes before the Geometry's Vertices");
    return AddFbxPolygons(pvi, where, &m);
  }
};

// ------------------------------------------------------------------ binary FBX

class FbxBinary {
 public:
  FbxBinary(const std::string& bytes, const std::string& path) : b_(bytes), path_(path) {}

  Status Read(std::vector<ControlPointMesh>* out) {
    if (b_.size() < 27) return Status::BadInput(path_ + ": FBX: the header is cut short");
    uint32_t version = 0;
    std::memcpy(&version, b_.data() + 23, 4);
    wide_ = version >= 7500;
    geometries_.out = out;
    return List(27, b_.size(), 0, "");
  }

 private:
  template <typename T>
  bool Get(size_t at, T* v) const {
    if (at > b_.size() || b_.size() - at < sizeof(T)) return false;
    std::memcpy(v, b_.data() + at, sizeof(T));
    return true;
  }

  Status Cut(const std::string& what, size_t at) const {
    return Status::BadInput(path_ + ": FBX: " + what + " at byte " + std::to_string(at) + " reads past its end");
  }

  // Records from `at` to `end`, children of `parent` (a record's name).
  Status List(size_t at, size_t end, int depth, const std::string& parent) {
    if (depth > kMaxDepth) return Status::BadInput(path_ + ": FBX: records nested deeper than 128");
    const size_t header = wide_ ? 25 : 13;
    while (at + header <= end) {
      uint64_t rec_end = 0, props = 0, prop_bytes = 0;
      uint8_t name_len = 0;
      bool ok;
      if (wide_) {
        ok = Get(at, &rec_end) && Get(at + 8, &props) && Get(at + 16, &prop_bytes) && Get(at + 24, &name_len);
      } else {
        uint32_t e = 0, p = 0, pb = 0;
        ok = Get(at, &e) && Get(at + 4, &p) && Get(at + 8, &pb) && Get(at + 12, &name_len);
        rec_end = e, props = p, prop_bytes = pb;
      }
      if (!ok) return Cut("a record", at);
      if (rec_end == 0) return Status::Ok();  // the list's closing null record
      const size_t name_at = at + header;
      if (rec_end <= at || rec_end > end || name_at + name_len > rec_end || prop_bytes > rec_end - name_at - name_len) {
        return Cut("a record", at);
      }
      const std::string name = b_.substr(name_at, name_len);
      const size_t props_at = name_at + name_len;
      Status s = Record(name, parent, props_at, props, props_at + prop_bytes, depth);
      if (!s.ok()) return s;
      s = List(props_at + prop_bytes, rec_end, depth + 1, name);
      if (!s.ok()) return s;
      at = rec_end;
    }
    return Status::Ok();
  }

  // One record's properties: a Geometry's name opens a mesh; the arrays of
  // Vertices and PolygonVertexIndex (children of a Geometry, or of a 6.x
  // Model) fill it.
  Status Record(const std::string& name, const std::string& parent, size_t at, uint64_t count, size_t end, int depth) {
    const bool mesh_parent = parent == "Geometry" || parent == "Model";
    if ((name == "Geometry" || name == "Model") && depth <= 2) {
      geometries_.Open("");
      // Its name: the second property ("Name\0\1Geometry") or the first (6.x).
      size_t p = at;
      for (uint64_t i = 0; i < count && i < 2 && p < end; ++i) {
        char type = b_[p];
        if (type == 'S') {
          uint32_t len = 0;
          if (end - p < 5 || !Get(p + 1, &len) || len > end - p - 5) return Cut("a string", p);
          geometries_.Open(b_.substr(p + 5, len));
          break;
        } else {
          size_t skip = 0;
          Status st = SkipProperty(p, end, &skip);
          if (!st.ok()) return st;
          p += skip;
        }
      }
      return Status::Ok();
    }
    if (!mesh_parent || (name != "Vertices" && name != "PolygonVertexIndex") || count < 1) return Status::Ok();
    const std::string where = path_ + ": FBX: " + parent + " '" + Printable(geometries_.label) + "' " + name;
    std::vector<double> values;
    Status s = NumberArray(at, end, where, &values);
    if (!s.ok()) return s;
    return geometries_.Store(name, &values, where);
  }

  Status SkipProperty(size_t p, size_t end, size_t* bytes) const {
    const char type = b_[p];
    size_t n = 0;
    switch (type) {
      case 'Y': n = 2; break;
      case 'C': case 'B': n = 1; break;
      case 'I': case 'F': n = 4; break;
      case 'D': case 'L': n = 8; break;
      case 'S': case 'R': {
        uint32_t len = 0;
        if (!Get(p + 1, &len)) return Cut("a property", p);
        n = 4 + size_t(len);
        break;
      }
      case 'f': case 'd': case 'l': case 'i': case 'b': {
        uint32_t compressed = 0;
        if (!Get(p + 9, &compressed)) return Cut("an array", p);
        n = 12 + size_t(compressed);
        break;
      }
      default:
        return Status::BadInput(path_ + ": FBX: property type '" + Printable(std::string(1, type)) + "' at byte " +
                                std::to_string(p) + " is not one of FBX's");
    }
    if (1 + n > end - p) return Cut("a property", p);
    *bytes = 1 + n;
    return Status::Ok();
  }

  // The first property as numbers: an array (plain or zlib), or scalars.
  Status NumberArray(size_t p, size_t end, const std::string& where, std::vector<double>* values) const {
    if (p >= end) return Status::BadInput(where + ": has no values");
    const char type = b_[p];
    size_t elem = 0;
    switch (type) {
      case 'f': case 'i': elem = 4; break;
      case 'd': case 'l': elem = 8; break;
      default:
        return Status::BadInput(where + ": is not an array of numbers (property type '" + Printable(std::string(1, type)) + "')");
    }
    uint32_t length = 0, encoding = 0, compressed = 0;
    if (end - p < 13 || !Get(p + 1, &length) || !Get(p + 5, &encoding) || !Get(p + 9, &compressed) ||
        compressed > end - p - 13) {
      return Cut(where.substr(path_.size() + 2), p);
    }
    const uint64_t raw_bytes = uint64_t(length) * elem;
    // zlib inflates at most 1032:1; an array that claims more is refused
    // before anything is allocated.
    // Nor more than 256 bytes per byte of the file: real arrays inflate a few
    // times, and a claim past that would only cost memory.
    if ((encoding == 0 && raw_bytes != compressed) || (encoding == 1 && raw_bytes > 1032 * uint64_t(compressed) + 64) ||
        raw_bytes > 256 * uint64_t(b_.size()) + (1u << 20) || encoding > 1) {
      return Status::BadInput(where + ": " + std::to_string(length) + " values in " + std::to_string(compressed) +
                              " bytes (encoding " + std::to_string(encoding) + ") do not fit");
    }
    std::string raw;
    const char* data = b_.data() + p + 13;
    if (encoding == 1) {
      raw.resize(raw_bytes);
      uLongf got = static_cast<uLongf>(raw_bytes);
      const int z = uncompress(reinterpret_cast<Bytef*>(raw.data()), &got, reinterpret_cast<const Bytef*>(data), compressed);
      if (z != Z_OK || got != raw_bytes) return Status::BadInput(where + ": its compressed array does not inflate to its length");
      data = raw.data();
    }
    values->resize(length);
    for (uint32_t i = 0; i < length; ++i) {
      const char* q = data + size_t(i) * elem;
      switch (type) {
        case 'f': { float v; std::memcpy(&v, q, 4); (*values)[i] = v; break; }
        case 'd': { double v; std::memcpy(&v, q, 8); (*values)[i] = v; break; }
        case 'i': { int32_t v; std::memcpy(&v, q, 4); (*values)[i] = v; break; }
        default: { int64_t v; std::memcpy(&v, q, 8); (*values)[i] = static_cast<double>(v); break; }
      }
    }
    return Status::Ok();
  }

  const std::string& b_;
  const std::string& path_;
  bool wide_ = false;
  FbxGeometries geometries_;
};

// ------------------------------------------------------------------- ASCII FBX

class FbxAscii {
 public:
  FbxAscii(const std::string& text, const std::string& path) : t_(text), path_(path) {}

  Status Read(std::vector<ControlPointMesh>* out) {
    geometries_.out = out;
    return Nodes(0, "");
  }

 private:
  void Space() {
    while (at_ < t_.size()) {
      const char c = t_[at_];
      if (c == ';') {
        while (at_ < t_.size() && t_[at_] != '\n') ++at_;
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
        ++at_;
      } else {
        return;
      }
    }
  }
  // The line at at_, counted on from the last call (at_ only moves on).
  int Line() const {
    for (; counted_ < at_ && counted_ < t_.size(); ++counted_) line_ += t_[counted_] == '\n';
    return line_;
  }
  Status Error(const std::string& what) const { return Status::BadInput(AtLine(path_, Line(), "FBX: " + what)); }

  static bool NameChar(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '|' || c == '-' || c == '.' || c == '+';
  }

  // One value token: a string, a number or a word, or *N.
  Status Value(std::string_view* token, bool* is_string) {
    Space();
    *is_string = false;
    if (at_ >= t_.size()) return Error("a value is cut short");
    if (t_[at_] == '"') {
      const size_t end = t_.find('"', at_ + 1);
      if (end == std::string::npos) return Error("a string is not closed");
      *token = std::string_view(t_).substr(at_ + 1, end - at_ - 1);
      *is_string = true;
      at_ = end + 1;
      return Status::Ok();
    }
    const size_t begin = at_;
    if (t_[at_] == '*') ++at_;
    while (at_ < t_.size() && NameChar(t_[at_])) ++at_;
    if (at_ == begin) return Error("'" + Printable(t_.substr(at_, 1)) + "' where a value belongs");
    *token = std::string_view(t_).substr(begin, at_ - begin);
    return Status::Ok();
  }

  // Nodes until '}' (depth > 0) or the end of the text.
  Status Nodes(int depth, const std::string& parent) {
    if (depth > kMaxDepth) return Error("nodes nested deeper than 128");
    while (true) {
      Space();
      if (at_ >= t_.size()) return depth == 0 ? Status::Ok() : Error("a '{' is not closed");
      if (t_[at_] == '}') {
        if (depth == 0) return Error("a '}' closes nothing");
        ++at_;
        return Status::Ok();
      }
      const size_t begin = at_;
      while (at_ < t_.size() && NameChar(t_[at_])) ++at_;
      const std::string name = t_.substr(begin, at_ - begin);
      if (name.empty() || at_ >= t_.size() || t_[at_] != ':') {
        return Error("'" + Printable(t_.substr(begin, 20)) + "' where a node's name and ':' belong");
      }
      ++at_;
      Status s = Node(name, depth, parent);
      if (!s.ok()) return s;
    }
  }

  // A node after its "Name:": properties (comma-separated), then children.
  Status Node(const std::string& name, int depth, const std::string& parent) {
    const bool geometry = (name == "Geometry" || name == "Model") && depth <= 1;
    const bool array = (parent == "Geometry" || parent == "Model") && (name == "Vertices" || name == "PolygonVertexIndex");
    const bool values_node = name == "a" && (parent == "Vertices" || parent == "PolygonVertexIndex") && collecting_;
    std::vector<std::string_view> props;
    Space();
    if (at_ < t_.size() && t_[at_] != '{' && t_[at_] != '}') {
      while (true) {
        std::string_view v;
        bool is_string = false;
        Status s = Value(&v, &is_string);
        if (!s.ok()) return s;
        if (array || values_node || geometry) props.push_back(v);
        Space();
        if (at_ < t_.size() && t_[at_] == ',') {
          ++at_;
          continue;
        }
        // A word with ':' after it is the next node, not a value.
        break;
      }
    }
    if (geometry) {
      // 7.x: Geometry: id, "Geometry::Name", "Mesh"; 6.x: Model: "Model::Name", "Mesh".
      geometries_.Open(std::string(props.size() >= 3 ? props[1] : (props.empty() ? std::string_view() : props[0])));
    }
    std::string where = "Geometry '" + Printable(geometries_.label) + "' " + (array ? name : parent);
    Status s;
    if (array) {
      collecting_ = true;
      values_.clear();
      // 6.x: the values are the properties; 7.x: "*N" and an 'a' child.
      for (std::string_view p : props) {
        if (!p.empty() && p[0] == '*') continue;
        s = AddNumber(p, where);
        if (!s.ok()) return s;
      }
    }
    if (values_node) {
      for (std::string_view p : props) {
        s = AddNumber(p, where);
        if (!s.ok()) return s;
      }
    }
    Space();
    if (at_ < t_.size() && t_[at_] == '{') {
      ++at_;
      s = Nodes(depth + 1, name);
      if (!s.ok()) return s;
    }
    if (array) {
      collecting_ = false;
      return Finish(name, where);
    }
    return Status::Ok();
  }

  Status AddNumber(std::string_view token, const std::string& where) {
    double v = 0;
    if (!ParseDouble(token, &v)) return Error(where + ": '" + Printable(token) + "' is not a number");
    values_.push_back(v);
    return Status::Ok();
  }

  Status Finish(const std::string& name, const std::string& where) {
    return geometries_.Store(name, &values_, AtLine(path_, Line(), "FBX: " + where));
  }

  const std::string& t_;
  const std::string& path_;
  size_t at_ = 0;
  mutable size_t counted_ = 0;
  mutable int line_ = 1;
  FbxGeometries geometries_;
  bool collecting_ = false;
  std::vector<double> values_;
};

}  // namespace

Status ReadFbxControlPoints(const std::string& bytes, const std::string& path, std::vector<ControlPointMesh>* out) {
  out->clear();
  static const char kMagic[] = "Kaydara FBX Binary";
  Status s = bytes.compare(0, sizeof(kMagic) - 1, kMagic) == 0 ? FbxBinary(bytes, path).Read(out)
                                                               : FbxAscii(bytes, path).Read(out);
  if (!s.ok()) return s;
  // Shapes (blend shapes) and other geometries without polygons are not meshes.
  std::vector<ControlPointMesh> meshes;
  for (ControlPointMesh& m : *out)
    if (!m.points.empty() && !m.polygon_sizes.empty()) meshes.push_back(std::move(m));
  *out = std::move(meshes);
  return Status::Ok();
}

}  // namespace skinfit
