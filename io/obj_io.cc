#include "io/obj_io.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "io/atomic_file.h"
#include "io/input_files.h"
#include "io/messages.h"
#include "io/target_pick.h"
#include "io/text_util.h"

namespace skinfit {

namespace {

// Resolves a 1-based or negative OBJ index against `count` items seen so far.
bool ResolveIndex(std::string_view token, int count, int* index) {
  int i = 0;
  if (!ParseInt(token, &i) || i == 0) return false;
  const long long resolved = i > 0 ? static_cast<long long>(i) - 1 : static_cast<long long>(count) + i;
  if (resolved < 0 || resolved >= count) return false;
  *index = static_cast<int>(resolved);
  return true;
}

}  // namespace

namespace {

inline bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// The whitespace-separated tokens of one line into *tok (cleared; its
// capacity is kept, so a file's lines allocate nothing after the first).
void Tokens(std::string_view line, std::vector<std::string_view>* tok) {
  tok->clear();
  const char* p = line.data();
  const char* end = p + line.size();
  while (p < end) {
    while (p < end && IsBlank(*p)) ++p;
    const char* q = p;
    while (q < end && !IsBlank(*q)) ++q;
    if (q > p) tok->emplace_back(p, static_cast<size_t>(q - p));
    p = q;
  }
}

// The decimal at [q, end) when it is [-]digits[.digits] with a mantissa
// below 2^53 (about 15 significant digits) and at most 22 digits after the
// point, no exponent (what exporters write): the mantissa and the power of
// ten are exact doubles, so one division gives the correctly rounded value,
// as from_chars does (Clinger's fast path). Returns the end of the number,
// or null to leave it to from_chars.
inline const char* ShortDecimal(const char* q, const char* end, double* x) {
  const bool negative = q < end && *q == '-';
  if (negative) ++q;
  uint64_t m = 0;
  int digits = 0, fraction = -1;
  for (; q < end; ++q) {
    if (*q >= '0' && *q <= '9') {
      if (++digits > 19) return nullptr;
      m = 10 * m + static_cast<uint64_t>(*q - '0');
      if (fraction >= 0) ++fraction;
    } else if (*q == '.' && fraction < 0) {
      fraction = 0;
    } else {
      break;
    }
  }
  if (digits == 0 || (q < end && (*q == 'e' || *q == 'E')) || m >= (uint64_t{1} << 53) || fraction > 22) return nullptr;
  static constexpr double kPow10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                        1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const double v = static_cast<double>(m) / kPow10[fraction > 0 ? fraction : 0];
  *x = negative ? -v : v;
  return q;
}

// A number at *p (a leading '+' allowed, as ParseDouble), then blanks;
// false (and *p unchanged) if there is none or it is not finite.
inline bool Number(const char** p, const char* end, double* x) {
  const char* q = *p;
  if (q < end && *q == '+') {
    ++q;
    if (q == end || *q == '+' || *q == '-') return false;
  }
  if (const char* fast = ShortDecimal(q, end, x)) {
    q = fast;
  } else {
    const auto r = std::from_chars(q, end, *x, std::chars_format::general);
    if (r.ec != std::errc() || !std::isfinite(*x)) return false;
    q = r.ptr;
  }
  if (q < end && !IsBlank(*q) && *q != '\n') return false;  // "1.5x": let the careful path name it
  while (q < end && IsBlank(*q) && *q != '\r') ++q;
  *p = q;
  return true;
}

// The common "v x y z" line (p after "v "): the three numbers and the line's
// end, or false to leave the line to the careful path (which words the
// error, or reads what this one does not, such as a w or vertex colours).
inline bool FastVertex(const char* p, const char* end, std::vector<double>* pos, const char** next) {
  double x[3];
  for (double& xi : x)
    if (!Number(&p, end, &xi)) return false;
  if (p < end && *p != '\n' && *p != '\r') return false;
  pos->insert(pos->end(), x, x + 3);
  *next = p;
  return true;
}

// An OBJ index at *p resolved against `count` (1-based or negative), or
// false.
inline bool FastIndex(const char** p, const char* end, int count, int* index) {
  int i = 0;
  const auto r = std::from_chars(*p, end, i);
  if (r.ec != std::errc() || i == 0) return false;
  const long long resolved = i > 0 ? static_cast<long long>(i) - 1 : static_cast<long long>(count) + i;
  if (resolved < 0 || resolved >= count) return false;
  *index = static_cast<int>(resolved);
  *p = r.ptr;
  return true;
}

// The common face line (p after "f "): corners "v", "v/t", "v//n" or
// "v/t/n" with indices in range, fan-triangulated into *tris, corners with
// a normal into *corners; false leaves the line to the careful path.
inline bool FastFace(const char* p, const char* end, int nv, int nn, std::vector<int>* face,
                     std::vector<std::pair<int, int>>* corners, std::vector<int>* tris, const char** next) {
  face->clear();
  const size_t corners_before = corners->size();
  while (p < end && *p != '\n' && *p != '\r') {
    int vi = 0, ni = -1;
    if (!FastIndex(&p, end, nv, &vi)) break;
    if (p < end && *p == '/') {
      ++p;
      if (p < end && *p != '/') {  // a texture index: skipped
        int ti = 0;
        const auto r = std::from_chars(p, end, ti);
        if (r.ec != std::errc()) break;
        p = r.ptr;
      }
      if (p < end && *p == '/') {
        ++p;
        if (!FastIndex(&p, end, nn, &ni)) break;
      }
    }
    if (p < end && !IsBlank(*p) && *p != '\n') break;
    while (p < end && IsBlank(*p) && *p != '\r') ++p;
    face->push_back(vi);
    if (ni >= 0) corners->emplace_back(vi, ni);
  }
  if ((p < end && *p != '\n' && *p != '\r') || face->size() < 3) {
    corners->resize(corners_before);
    return false;
  }
  for (size_t i = 1; i + 1 < face->size(); ++i) {
    tris->push_back((*face)[0]);
    tris->push_back((*face)[i]);
    tris->push_back((*face)[i + 1]);
  }
  *next = p;
  return true;
}

// What ParseObj gathers line by line.
struct ObjData {
  std::vector<ObjObject> found;
  std::vector<double> pos, nrm;
  std::vector<int> tris;
  // Face corners: (vertex, normal or -1), resolved after all lines are read
  // so that a vn after the face is still an error rather than a crash.
  std::vector<std::pair<int, int>> corner_normals;
};

// A face line's tokens (slow path): corners resolved, fanned into triangles.
Status ObjFace(const std::vector<std::string_view>& tok, const std::string& name, int line_number, ObjData* d,
               std::vector<int>* face) {
  if (tok.size() < 4) return Status::BadInput(AtLine(name, line_number, "a face needs at least 3 vertices"));
  const int nv = static_cast<int>(d->pos.size() / 3);
  const int nn = static_cast<int>(d->nrm.size() / 3);
  face->clear();
  for (size_t i = 1; i < tok.size(); ++i) {
    std::string_view c = tok[i];
    const size_t s1 = c.find('/');
    std::string_view vs = c.substr(0, s1);
    int vi, ni = -1;
    if (!ResolveIndex(vs, nv, &vi)) {
      return Status::BadInput(AtLine(
          name, line_number,
          "face refers to vertex '" + std::string(vs) + "' but " + std::to_string(nv) + " vertices are defined"));
    }
    if (s1 != std::string_view::npos) {
      const size_t s2 = c.find('/', s1 + 1);
      if (s2 != std::string_view::npos && s2 + 1 < c.size()) {
        std::string_view ns = c.substr(s2 + 1);
        if (!ResolveIndex(ns, nn, &ni)) {
          return Status::BadInput(AtLine(name, line_number,
                                         "face refers to normal '" + std::string(ns) + "' but " + std::to_string(nn) +
                                             " normals are defined"));
        }
      }
    }
    face->push_back(vi);
    if (ni >= 0) d->corner_normals.emplace_back(vi, ni);
  }
  for (size_t i = 1; i + 1 < face->size(); ++i) {
    d->tris.push_back((*face)[0]);
    d->tris.push_back((*face)[i]);
    d->tris.push_back((*face)[i + 1]);
  }
  return Status::Ok();
}

// One line the fast paths did not take (slow path): o, v, vn and f
// statements; comments and other statements are skipped.
Status ObjLine(std::string_view line, const std::string& name, int line_number, ObjData* d,
               std::vector<std::string_view>* tok, std::vector<int>* face) {
  size_t first = 0;
  while (first < line.size() && IsBlank(line[first])) ++first;
  if (first == line.size() || line[first] == '#') return Status::Ok();
  // Only the statements read below need their tokens.
  const char c0 = line[first];
  if (c0 != 'v' && c0 != 'f' && c0 != 'o') return Status::Ok();
  Tokens(line, tok);
  const std::string_view kw = (*tok)[0];
  if (kw == "o") {
    const int nv = static_cast<int>(d->pos.size() / 3);
    if (d->found.empty() && nv > 0) d->found.push_back(ObjObject{"", 0, 0});
    if (!d->found.empty()) d->found.back().vertex_count = nv - d->found.back().first_vertex;
    std::string object_name(line.substr(line.find('o') + 1));
    object_name.erase(0, object_name.find_first_not_of(" \t"));
    object_name.erase(object_name.find_last_not_of(" \t\r") + 1);
    d->found.push_back(ObjObject{object_name, nv, 0});
  } else if (kw == "v" || kw == "vn") {
    // "v x y z [w]" (w and vertex colours ignored); "vn x y z".
    if (tok->size() < 4) return Status::BadInput(AtLine(name, line_number, std::string(kw) + " needs 3 numbers"));
    std::vector<double>& dst = kw == "v" ? d->pos : d->nrm;
    for (int i = 1; i <= 3; ++i) {
      double x;
      if (!ParseDouble((*tok)[i], &x)) {
        return Status::BadInput(AtLine(name, line_number, "'" + std::string((*tok)[i]) + "' is not a finite number"));
      }
      dst.push_back(x);
    }
  } else if (kw == "f") {
    return ObjFace(*tok, name, line_number, d, face);
  }
  return Status::Ok();
}

// The per-vertex normals, when the faces give each vertex one (else a warning).
void ObjNormals(const ObjData& d, const std::string& name, Mesh* mesh, Warnings* warnings) {
  const int v_count = mesh->vertex_count();
  if (d.nrm.empty() || v_count == 0) return;
  std::vector<int> normal_of(v_count, -1);
  bool consistent = true;
  for (const auto& [v, n] : d.corner_normals) {
    if (n < 0) continue;
    if (normal_of[v] >= 0 && normal_of[v] != n) {
      const Eigen::Vector3d a(&d.nrm[3 * normal_of[v]]), b(&d.nrm[3 * n]);
      if (a != b) consistent = false;
    }
    normal_of[v] = n;
  }
  bool complete = true;
  for (int n : normal_of) complete = complete && n >= 0;
  if (consistent && complete) {
    mesh->normals.resize(3, v_count);
    for (int v = 0; v < v_count; ++v) mesh->normals.col(v) = Eigen::Vector3d(&d.nrm[3 * normal_of[v]]).normalized();
  } else if (warnings) {
    warnings->push_back(name + ": normals are not one per vertex; ignored");
  }
}

}  // namespace

Status ParseObj(std::string_view text, const std::string& name, Mesh* mesh, Warnings* warnings,
                std::vector<ObjObject>* objects) {
  ObjData d;
  // A vertex line is at least "v a b c\n": a bound for the positions.
  d.pos.reserve(std::min<size_t>(text.size() / 4, 3 * (text.size() / 8 + 1)));
  std::vector<std::string_view> tok;
  std::vector<int> face;
  int line_number = 0;
  const char* const begin = text.data();
  const char* const end = begin + text.size();
  for (size_t at = 0; at < text.size();) {
    if ((text[at] == 'v' || text[at] == 'f') && at + 1 < text.size() && text[at + 1] == ' ') {
      const char* next = nullptr;
      const bool done =
          text[at] == 'v' ? FastVertex(begin + at + 2, end, &d.pos, &next)
                          : FastFace(begin + at + 2, end, static_cast<int>(d.pos.size() / 3),
                                     static_cast<int>(d.nrm.size() / 3), &face, &d.corner_normals, &d.tris, &next);
      if (done) {
        ++line_number;
        at = static_cast<size_t>(next - begin);
        if (at < text.size()) at += (text[at] == '\r' && at + 1 < text.size() && text[at + 1] == '\n') ? 2 : 1;
        continue;
      }
    }
    // One line: up to \n, \r or \r\n (as SplitLines counts them).
    size_t eol = at;
    while (eol < text.size() && text[eol] != '\n' && text[eol] != '\r') ++eol;
    const std::string_view line = text.substr(at, eol - at);
    ++line_number;
    at = eol + 1;
    if (eol < text.size() && text[eol] == '\r' && at < text.size() && text[at] == '\n') ++at;
    Status s = ObjLine(line, name, line_number, &d, &tok, &face);
    if (!s.ok()) return s;
  }
  const int v_count = static_cast<int>(d.pos.size() / 3);
  if (!d.found.empty()) d.found.back().vertex_count = v_count - d.found.back().first_vertex;
  if (objects) *objects = std::move(d.found);
  *mesh = Mesh();
  mesh->positions = Eigen::Map<const Eigen::Matrix3Xd>(d.pos.data(), 3, v_count);
  mesh->triangles = Eigen::Map<const Eigen::Matrix3Xi>(d.tris.data(), 3, static_cast<int>(d.tris.size() / 3));
  mesh->parts.push_back(MeshPart{name, 0, v_count});
  ObjNormals(d, name, mesh, warnings);
  return Status::Ok();
}

Status ReadObj(const std::string& path, Mesh* mesh, Warnings* warnings, std::vector<ObjObject>* objects) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseObj(text, path, mesh, warnings, objects);
}

Status ChooseObjObject(const std::string& path, const Mesh& mesh, const std::vector<ObjObject>& objects,
                       const std::string& wanted, const std::string& rig_name, int vertex_count,
                       Eigen::Matrix3Xd* positions) {
  if (objects.size() <= 1 && wanted.empty()) {
    *positions = mesh.positions;
    return Status::Ok();
  }
  std::vector<TargetPart> parts;
  for (const ObjObject& o : objects) parts.push_back(TargetPart{{o.name}, o.vertex_count});
  const int chosen = PickTargetPart(parts, wanted, rig_name, vertex_count);
  if (chosen < 0) {
    const std::string list = TargetPartList(parts);
    const std::string why = !wanted.empty() ? "has no object '" + wanted + "'"
                            : chosen == kSeveralParts
                                ? "has several objects with the rig's " + std::to_string(vertex_count) + " vertices"
                                : "has no object named like the rig's mesh ('" + rig_name + "') or with its " +
                                      std::to_string(vertex_count) + " vertices";
    if (list.empty()) return Status::BadInput(path + ": " + why + "; it has no objects ('o' lines)");
    return Status::BadInput(path + ": " + why + "; it has " + list + ": set \"target_object\" in the manifest");
  }
  const ObjObject& o = objects[chosen];
  *positions = mesh.positions.middleCols(o.first_vertex, o.vertex_count);
  return Status::Ok();
}

std::string FormatObj(const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xd& normals,
                      const Eigen::Matrix3Xi& triangles, int digits) {
  std::string out;
  out.reserve(static_cast<size_t>(positions.cols()) * 40 + static_cast<size_t>(triangles.cols()) * 24);
  char buf[128];
  out += "# skinfit\n";
  for (int v = 0; v < positions.cols(); ++v) {
    std::snprintf(buf, sizeof buf, "v %.*g %.*g %.*g\n", digits, positions(0, v), digits, positions(1, v), digits,
                  positions(2, v));
    out += buf;
  }
  const bool with_normals = normals.cols() == positions.cols() && normals.cols() > 0;
  if (with_normals) {
    for (int v = 0; v < normals.cols(); ++v) {
      std::snprintf(buf, sizeof buf, "vn %.*g %.*g %.*g\n", digits, normals(0, v), digits, normals(1, v), digits,
                    normals(2, v));
      out += buf;
    }
  }
  for (int t = 0; t < triangles.cols(); ++t) {
    const int a = triangles(0, t) + 1, b = triangles(1, t) + 1, c = triangles(2, t) + 1;
    if (with_normals) {
      std::snprintf(buf, sizeof buf, "f %d//%d %d//%d %d//%d\n", a, a, b, b, c, c);
    } else {
      std::snprintf(buf, sizeof buf, "f %d %d %d\n", a, b, c);
    }
    out += buf;
  }
  return out;
}

Status WriteObj(const std::string& path, const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xd& normals,
                const Eigen::Matrix3Xi& triangles, int digits) {
  return WriteFileAtomically(path, FormatObj(positions, normals, triangles, digits));
}

}  // namespace skinfit
