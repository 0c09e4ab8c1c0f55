// The Collada half of io/control_points.h: a small XML reader (elements,
// attributes and text; no entity is expanded, no external reference read)
// and what skinfit takes or checks of the document.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <string_view>

#include "io/control_points.h"
#include "io/messages.h"
#include "io/text_util.h"

namespace skinfit {

namespace {

struct Element {
  std::string name;  // without a namespace prefix
  std::vector<std::pair<std::string, std::string>> attributes;
  std::string text;  // the element's own text, its pieces joined by a blank
  std::vector<std::unique_ptr<Element>> children;
  int line = 0;

  const std::string* Attribute(const std::string& key) const {
    for (const auto& [k, v] : attributes)
      if (k == key) return &v;
    return nullptr;
  }
  std::string Label() const {
    const std::string* id = Attribute("id");
    return "<" + name + (id ? " id=\"" + *id + "\"" : "") + "> (line " + std::to_string(line) + ")";
  }
  std::vector<const Element*> Children(const std::string& n) const {
    std::vector<const Element*> out;
    for (const auto& c : children)
      if (c->name == n) out.push_back(c.get());
    return out;
  }
  const Element* Child(const std::string& n) const {
    for (const auto& c : children)
      if (c->name == n) return c.get();
    return nullptr;
  }
};

class Xml {
 public:
  Xml(const std::string& text, const std::string& path) : t_(text), path_(path) {}

  Status Parse(Element* root) {
    root->name = "";
    std::vector<Element*> open = {root};
    while (at_ < t_.size()) {
      const size_t lt = t_.find('<', at_);
      const size_t stop = lt == std::string::npos ? t_.size() : lt;
      AddText(open.back(), at_, stop);
      Advance(stop);
      if (lt == std::string::npos) break;
      if (t_.compare(at_, 4, "<!--") == 0) {
        Status s = Skip("-->");
        if (!s.ok()) return s;
      } else if (t_.compare(at_, 9, "<![CDATA[") == 0) {
        const size_t end = t_.find("]]>", at_ + 9);
        if (end == std::string::npos) return Error("a CDATA section is not closed");
        AddText(open.back(), at_ + 9, end);
        Advance(end + 3);
      } else if (t_.compare(at_, 2, "<?") == 0) {
        Status s = Skip("?>");
        if (!s.ok()) return s;
      } else if (t_.compare(at_, 2, "<!") == 0) {
        // <!DOCTYPE ...> with an internal subset [...]: skipped whole, its
        // entities never expanded.
        const size_t bracket = t_.find('[', at_), close = t_.find('>', at_);
        if (bracket != std::string::npos && bracket < close) {
          const size_t end = t_.find("]>", bracket);
          if (end == std::string::npos) return Error("a DOCTYPE is not closed");
          Advance(end + 2);
        } else {
          Status s = Skip(">");
          if (!s.ok()) return s;
        }
      } else if (t_.compare(at_, 2, "</") == 0) {
        const size_t end = t_.find('>', at_);
        if (end == std::string::npos) return Error("a closing tag is not closed");
        std::string name = Local(Trim(t_.substr(at_ + 2, end - at_ - 2)));
        if (open.size() < 2 || open.back()->name != name) {
          return Error("</" + name + "> closes " + (open.size() < 2 ? "nothing" : "<" + open.back()->name + ">"));
        }
        open.pop_back();
        Advance(end + 1);
      } else {
        if (open.size() > 256) return Error("elements nested deeper than 256");
        auto e = std::make_unique<Element>();
        e->line = line_;
        bool self_closing = false;
        Status s = Tag(e.get(), &self_closing);
        if (!s.ok()) return s;
        Element* raw = e.get();
        open.back()->children.push_back(std::move(e));
        if (!self_closing) open.push_back(raw);
      }
    }
    if (open.size() > 1) return Error("<" + open.back()->name + "> is not closed");
    return Status::Ok();
  }

 private:
  static std::string Trim(const std::string& s) {
    const size_t b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return "";
    return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
  }
  static std::string Local(const std::string& name) {
    const size_t colon = name.find(':');
    return colon == std::string::npos ? name : name.substr(colon + 1);
  }
  void Advance(size_t to) {
    for (size_t i = at_; i < to && i < t_.size(); ++i) line_ += t_[i] == '\n';
    at_ = to;
  }
  Status Error(const std::string& what) const { return Status::BadInput(AtLine(path_, line_, "Collada: " + what)); }
  Status Skip(const char* end_marker) {
    const size_t end = t_.find(end_marker, at_);
    if (end == std::string::npos) return Error(std::string("a markup section is not closed by '") + end_marker + "'");
    Advance(end + std::strlen(end_marker));
    return Status::Ok();
  }
  void AddText(Element* e, size_t from, size_t to) {
    if (to <= from) return;
    std::string_view piece(t_.data() + from, to - from);
    if (piece.find_first_not_of(" \t\r\n") == std::string_view::npos) return;
    if (!e->text.empty()) e->text.push_back(' ');
    e->text.append(piece);
  }
  // "<name a="x" b='y'>" or "<name/>" at at_.
  Status Tag(Element* e, bool* self_closing) {
    size_t i = at_ + 1;
    const size_t begin = i;
    while (i < t_.size() && !std::isspace(static_cast<unsigned char>(t_[i])) && t_[i] != '>' && t_[i] != '/') ++i;
    e->name = Local(t_.substr(begin, i - begin));
    if (e->name.empty()) return Error("'<' where a tag belongs");
    while (true) {
      while (i < t_.size() && std::isspace(static_cast<unsigned char>(t_[i]))) ++i;
      if (i >= t_.size()) return Error("<" + e->name + "> is not closed");
      if (t_[i] == '>') {
        Advance(i + 1);
        return Status::Ok();
      }
      if (t_[i] == '/' && i + 1 < t_.size() && t_[i + 1] == '>') {
        *self_closing = true;
        Advance(i + 2);
        return Status::Ok();
      }
      const size_t key_begin = i;
      while (i < t_.size() && t_[i] != '=' && t_[i] != '>' && !std::isspace(static_cast<unsigned char>(t_[i]))) ++i;
      const std::string key = Local(t_.substr(key_begin, i - key_begin));
      while (i < t_.size() && std::isspace(static_cast<unsigned char>(t_[i]))) ++i;
      if (i >= t_.size() || t_[i] != '=') return Error("<" + e->name + ">: attribute '" + key + "' has no value");
      ++i;
      while (i < t_.size() && std::isspace(static_cast<unsigned char>(t_[i]))) ++i;
      if (i >= t_.size() || (t_[i] != '"' && t_[i] != '\'')) return Error("<" + e->name + ">: attribute '" + key + "' is not quoted");
      const size_t end = t_.find(t_[i], i + 1);
      if (end == std::string::npos) return Error("<" + e->name + ">: attribute '" + key + "' is not closed");
      e->attributes.emplace_back(key, t_.substr(i + 1, end - i - 1));
      i = end + 1;
    }
  }

  const std::string& t_;
  const std::string& path_;
  size_t at_ = 0;
  int line_ = 1;
};

// ------------------------------------------------------------ the document

class Collada {
 public:
  Collada(const Element& root, const std::string& path) : root_(root), path_(path) {}

  Status Read(std::vector<ControlPointMesh>* out) {
    Index(root_);
    Status s = CheckUpAxis();
    if (s.ok()) s = CheckAccessors(root_);
    if (s.ok()) s = CheckVertexWeights(root_);
    if (s.ok()) s = CheckKeyTimes();
    if (s.ok()) s = Meshes(root_, out);
    return s;
  }

 private:
  Status Bad(const Element& e, const std::string& what) const {
    return Status::BadInput(path_ + ": Collada: " + e.Label() + ": " + what);
  }

  void Index(const Element& e) {
    if (const std::string* id = e.Attribute("id")) ids_.emplace(*id, &e);
    for (const auto& c : e.children) Index(*c);
  }

  const Element* Reference(const std::string* uri) const {
    if (!uri || uri->empty() || (*uri)[0] != '#') return nullptr;  // external references are not followed
    auto it = ids_.find(uri->substr(1));
    return it == ids_.end() ? nullptr : it->second;
  }

  static bool Integer(const std::string* text, long long lo, long long* v) {
    if (!text) return false;
    double d = 0;
    if (!ParseDouble(*text, &d) || d != std::floor(d) || d < static_cast<double>(lo) || d > 2147483647.0) return false;
    *v = static_cast<long long>(d);
    return true;
  }

  static std::vector<std::string_view> Tokens(const std::string& text) {
    std::vector<std::string_view> out;
    size_t i = 0;
    while (i < text.size()) {
      while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
      const size_t b = i;
      while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i]))) ++i;
      if (i > b) out.emplace_back(text.data() + b, i - b);
    }
    return out;
  }

  void Walk(const Element& e, const std::string& name, std::vector<const Element*>* out) const {
    if (e.name == name) out->push_back(&e);
    for (const auto& c : e.children) Walk(*c, name, out);
  }

  Status CheckUpAxis() const {
    std::vector<const Element*> axes;
    Walk(root_, "up_axis", &axes);
    for (const Element* a : axes) {
      std::string v = a->text;
      v.erase(0, v.find_first_not_of(" \t\r\n"));
      v.erase(v.find_last_not_of(" \t\r\n") + 1);
      if (v != "X_UP" && v != "Y_UP" && v != "Z_UP") {
        return Bad(*a, "'" + v.substr(0, 40) + "' is not X_UP, Y_UP or Z_UP");
      }
    }
    return Status::Ok();
  }

  // An array element's declared count, checked against its text.
  Status ArrayCount(const Element& array, long long* count) const {
    if (!Integer(array.Attribute("count"), 0, count)) return Bad(array, "its count is not a whole number of 0 or more");
    const size_t tokens = Tokens(array.text).size();
    if (static_cast<long long>(tokens) != *count) {
      return Bad(array, "its count is " + std::to_string(*count) + ", its text holds " + std::to_string(tokens) + " values");
    }
    return Status::Ok();
  }

  Status CheckAccessors(const Element& e) const {
    if (e.name == "accessor") {
      long long count = 0, stride = 1, offset = 0;
      if (!Integer(e.Attribute("count"), 0, &count)) return Bad(e, "its count is not a whole number of 0 or more");
      if (e.Attribute("stride") && !Integer(e.Attribute("stride"), 1, &stride)) {
        return Bad(e, "its stride '" + *e.Attribute("stride") + "' is not a whole number of 1 or more");
      }
      if (e.Attribute("offset") && !Integer(e.Attribute("offset"), 0, &offset)) {
        return Bad(e, "its offset '" + *e.Attribute("offset") + "' is not a whole number of 0 or more");
      }
      const long long params = static_cast<long long>(e.Children("param").size());
      if (params > stride) return Bad(e, std::to_string(params) + " params in a stride of " + std::to_string(stride));
      const Element* array = Reference(e.Attribute("source"));
      if (!array) return Bad(e, "its source names no array of the document");
      long long size = 0;
      Status s = ArrayCount(*array, &size);
      if (!s.ok()) return s;
      if (count > 0 && offset + (count - 1) * stride + std::max(params, 1ll) > size) {
        return Bad(e, std::to_string(count) + " elements of stride " + std::to_string(stride) + " from offset " +
                          std::to_string(offset) + " read past " + array->Label() + ", which holds " +
                          std::to_string(size) + " values");
      }
    }
    for (const auto& c : e.children) {
      Status s = CheckAccessors(*c);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }

  Status CheckVertexWeights(const Element& e) const {
    if (e.name == "vertex_weights") {
      long long joint_offset = -1;
      long long offsets = 0;
      for (const Element* in : e.Children("input")) {
        long long off = 0;
        if (!Integer(in->Attribute("offset"), 0, &off)) return Bad(*in, "its offset is not a whole number of 0 or more");
        offsets = std::max(offsets, off + 1);
        const std::string* sem = in->Attribute("semantic");
        if (sem && *sem == "JOINT") joint_offset = off;
      }
      const Element* v = e.Child("v");
      if (v && joint_offset >= 0 && offsets > 0) {
        const std::vector<std::string_view> t = Tokens(v->text);
        for (size_t i = static_cast<size_t>(joint_offset); i < t.size(); i += static_cast<size_t>(offsets)) {
          double j = 0;
          if (!ParseDouble(t[i], &j) || j != std::floor(j)) return Bad(*v, "entry " + std::to_string(i) + " is not an index");
          if (j < 0) {
            return Bad(*v, "joint index " + std::string(t[i]) + " at entry " + std::to_string(i) +
                               " (the bind shape) is not supported: weight the vertex to a joint");
          }
        }
      }
    }
    for (const auto& c : e.children) {
      Status s = CheckVertexWeights(*c);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }

  // Every sampler's INPUT (key times) finite.
  Status CheckKeyTimes() const {
    std::vector<const Element*> samplers;
    Walk(root_, "sampler", &samplers);
    for (const Element* sm : samplers) {
      for (const Element* in : sm->Children("input")) {
        const std::string* sem = in->Attribute("semantic");
        if (!sem || *sem != "INPUT") continue;
        const Element* source = Reference(in->Attribute("source"));
        const Element* array = source ? source->Child("float_array") : nullptr;
        if (!array) continue;
        const std::vector<std::string_view> t = Tokens(array->text);
        for (size_t k = 0; k < t.size(); ++k) {
          double v = 0;
          if (!ParseDouble(t[k], &v)) {
            return Bad(*sm, "key " + std::to_string(k) + " of its times (" + array->Label() + ") is '" +
                                std::string(t[k].substr(0, 30)) + "', not a finite number");
          }
        }
      }
    }
    return Status::Ok();
  }

  // A source's floats as its accessor reads them, `components` per element.
  Status SourceFloats(const Element& source, int components, std::vector<double>* out) const {
    const Element* tc = source.Child("technique_common");
    const Element* acc = tc ? tc->Child("accessor") : nullptr;
    const Element* array = source.Child("float_array");
    if (!acc || !array) return Bad(source, "has no float_array read by an accessor");
    long long count = 0, stride = 1, offset = 0;
    Integer(acc->Attribute("count"), 0, &count);
    if (acc->Attribute("stride")) Integer(acc->Attribute("stride"), 1, &stride);
    if (acc->Attribute("offset")) Integer(acc->Attribute("offset"), 0, &offset);
    if (stride < components) return Bad(*acc, "a stride of " + std::to_string(stride) + " for positions");
    const std::vector<std::string_view> t = Tokens(array->text);
    out->resize(static_cast<size_t>(count) * components);
    for (long long i = 0; i < count; ++i) {
      for (int c = 0; c < components; ++c) {
        const size_t k = static_cast<size_t>(offset + i * stride + c);
        double v = 0;
        if (k >= t.size() || !ParseDouble(t[k], &v)) {
          return Bad(*array, "value " + std::to_string(k) + " is not a finite number");
        }
        (*out)[static_cast<size_t>(i) * components + c] = v;
      }
    }
    return Status::Ok();
  }

  Status Meshes(const Element& e, std::vector<ControlPointMesh>* out) const {
    if (e.name == "geometry") {
      const Element* mesh = e.Child("mesh");
      if (mesh) {
        ControlPointMesh m;
        if (const std::string* id = e.Attribute("id")) m.name = *id;
        Status s = OneMesh(*mesh, &m);
        if (!s.ok()) return s;
        if (!m.polygon_sizes.empty()) out->push_back(std::move(m));
      }
      return Status::Ok();
    }
    for (const auto& c : e.children) {
      Status s = Meshes(*c, out);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }

  Status OneMesh(const Element& mesh, ControlPointMesh* m) const {
    const Element* vertices = mesh.Child("vertices");
    if (!vertices) return Status::Ok();
    const Element* positions = nullptr;
    for (const Element* in : vertices->Children("input")) {
      const std::string* sem = in->Attribute("semantic");
      if (sem && *sem == "POSITION") positions = Reference(in->Attribute("source"));
    }
    if (!positions) return Status::Ok();
    Status s = SourceFloats(*positions, 3, &m->points);
    if (!s.ok()) return s;
    const std::string* vid = vertices->Attribute("id");
    for (const auto& prim : mesh.children) {
      const std::string& kind = prim->name;
      if (kind != "triangles" && kind != "polylist" && kind != "polygons") continue;
      long long offsets = 0, vertex_offset = -1;
      for (const Element* in : prim->Children("input")) {
        long long off = 0;
        if (!Integer(in->Attribute("offset"), 0, &off)) return Bad(*in, "its offset is not a whole number of 0 or more");
        offsets = std::max(offsets, off + 1);
        const std::string* sem = in->Attribute("semantic");
        const std::string* src = in->Attribute("source");
        if (sem && *sem == "VERTEX" && src && vid && *src == "#" + *vid) vertex_offset = off;
      }
      if (vertex_offset < 0) continue;
      std::vector<int> sizes;
      std::vector<std::string_view> indices;
      std::vector<const Element*> ps = prim->Children("p");
      if (kind == "polygons") {
        for (const Element* p : ps) {
          const std::vector<std::string_view> t = Tokens(p->text);
          sizes.push_back(static_cast<int>(t.size() / static_cast<size_t>(offsets)));
          indices.insert(indices.end(), t.begin(), t.end());
        }
      } else {
        if (ps.empty()) continue;
        indices = Tokens(ps[0]->text);
        if (kind == "triangles") {
          sizes.assign(indices.size() / (3 * static_cast<size_t>(offsets)), 3);
        } else {
          const Element* vcount = prim->Child("vcount");
          if (!vcount) return Bad(*prim, "has no <vcount>");
          for (std::string_view c : Tokens(vcount->text)) {
            double n = 0;
            if (!ParseDouble(c, &n) || n != std::floor(n) || n < 0 || n > 1e6) return Bad(*vcount, "'" + std::string(c.substr(0, 20)) + "' is not a corner count");
            sizes.push_back(static_cast<int>(n));
          }
        }
      }
      size_t corner = 0;
      for (int size : sizes) {
        if ((corner + size) * static_cast<size_t>(offsets) > indices.size()) {
          return Bad(*prim, "its <p> holds " + std::to_string(indices.size()) + " indices, fewer than its polygons use");
        }
        for (int k = 0; k < size; ++k, ++corner) {
          double v = 0;
          const std::string_view tok = indices[corner * offsets + vertex_offset];
          if (!ParseDouble(tok, &v) || v != std::floor(v) || v < 0 || v >= m->point_count()) {
            return Bad(*prim, "corner " + std::to_string(corner) + " names position '" + std::string(tok.substr(0, 20)) +
                                  "' of " + std::to_string(m->point_count()));
          }
          m->corners.push_back(static_cast<int>(v));
        }
        m->polygon_sizes.push_back(size);
      }
    }
    return Status::Ok();
  }

  const Element& root_;
  const std::string& path_;
  std::map<std::string, const Element*> ids_;
};

}  // namespace

Status ReadColladaControlPoints(const std::string& bytes, const std::string& path, std::vector<ControlPointMesh>* out) {
  out->clear();
  Element root;
  Status s = Xml(bytes, path).Parse(&root);
  if (!s.ok()) return s;
  return Collada(root, path).Read(out);
}

}  // namespace skinfit
