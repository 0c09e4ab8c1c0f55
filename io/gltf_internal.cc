#include "io/gltf_internal.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

namespace skinfit {
namespace gltf_internal {

namespace {

int ComponentSize(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

int ComponentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT2:
      return 4;
    case TINYGLTF_TYPE_MAT3:
      return 9;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

// Byte offset of component c within an element (matrix columns start on
// 4-byte boundaries).
size_t ComponentOffset(int type, int component_type, int c) {
  const int cs = ComponentSize(component_type);
  int rows = 0;
  if (type == TINYGLTF_TYPE_MAT2) rows = 2;
  if (type == TINYGLTF_TYPE_MAT3) rows = 3;
  if (rows == 0 || cs == 4) return static_cast<size_t>(c) * cs;
  const size_t col_bytes = (static_cast<size_t>(rows) * cs + 3) & ~size_t(3);
  return (c / rows) * col_bytes + (c % rows) * cs;
}

double ReadComponent(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      uint8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? v / 255.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return normalized ? v / 4294967295.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

// Where the bytes of a bufferView are, checked against its buffer.
Status ViewSpan(const tinygltf::Model& model, int view_index, const std::string& what, const unsigned char** data,
                size_t* length, size_t* stride) {
  if (view_index < 0 || view_index >= static_cast<int>(model.bufferViews.size())) {
    return Status::BadInput(what + ": bufferView " + std::to_string(view_index) + " does not exist");
  }
  const tinygltf::BufferView& view = model.bufferViews[view_index];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
    return Status::BadInput(what + ": bufferView " + std::to_string(view_index) + " refers to a missing buffer");
  }
  const std::vector<unsigned char>& buf = model.buffers[view.buffer].data;
  if (view.byteOffset > buf.size() || view.byteLength > buf.size() - view.byteOffset) {
    return Status::BadInput(what + ": bufferView " + std::to_string(view_index) + " runs past the end of buffer " +
                            std::to_string(view.buffer) + " (" + std::to_string(buf.size()) + " bytes)");
  }
  *data = buf.data() + view.byteOffset;
  *length = view.byteLength;
  *stride = view.byteStride;
  return Status::Ok();
}

// Applies fn(element index, pointer to element bytes) to every element of the
// accessor (after sparse substitution), with every offset checked first.
template <typename Fn>
Status ForEachElement(const tinygltf::Model& model, int index, const std::string& what, ReadBudget* budget, Fn fn) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
    return Status::BadInput(what + ": accessor " + std::to_string(index) + " does not exist");
  }
  const tinygltf::Accessor& acc = model.accessors[index];
  const std::string where = what + " (accessor " + std::to_string(index) + ")";
  const size_t elem = ElementSize(acc.type, acc.componentType);
  if (elem == 0) return Status::BadInput(where + ": unknown type or component type");
  const size_t count = acc.count;
  const unsigned char* data = nullptr;
  size_t stride = 0;
  if (acc.bufferView >= 0) {
    size_t length;
    Status s = ViewSpan(model, acc.bufferView, where, &data, &length, &stride);
    if (!s.ok()) return s;
    if (stride == 0) stride = elem;
    if (stride < elem) return Status::BadInput(where + ": byteStride is smaller than an element");
    if (count > 0) {
      if (acc.byteOffset > length || (count - 1) > (length - acc.byteOffset) / stride ||
          (count - 1) * stride + elem > length - acc.byteOffset) {
        return Status::BadInput(where + ": " + std::to_string(count) + " elements do not fit in bufferView " +
                                std::to_string(acc.bufferView));
      }
    }
  } else if (!acc.sparse.isSparse) {
    return Status::BadInput(where + ": has neither a bufferView nor sparse values");
  }
  // Charged before anything of `count` size is allocated (a sparse accessor
  // without a bufferView is all zeros and can claim any count).
  const size_t components = static_cast<size_t>(ComponentCount(acc.type));
  const size_t most = std::numeric_limits<size_t>::max();
  const size_t values = count > most / components ? most : count * components;
  std::optional<ReadBudget> own;
  if (!budget) budget = &own.emplace(ReadBudget::ForModel(model, 0));
  Status taken = budget->Take(values, where);
  if (!taken.ok()) return taken;
  std::vector<unsigned char> zeros(elem, 0);
  std::vector<const unsigned char*> ptr(count, zeros.data());
  if (data) {
    for (size_t i = 0; i < count; ++i) ptr[i] = data + acc.byteOffset + i * stride;
  }
  if (acc.sparse.isSparse) {
    const size_t n = static_cast<size_t>(std::max(acc.sparse.count, 0));
    const int ics = ComponentSize(acc.sparse.indices.componentType);
    if (ics == 0 || acc.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_BYTE ||
        acc.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_SHORT ||
        acc.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
      return Status::BadInput(where + ": sparse indices have an invalid component type");
    }
    const unsigned char *idata, *vdata;
    size_t ilen, vlen, dummy;
    Status s = ViewSpan(model, acc.sparse.indices.bufferView, where + " sparse indices", &idata, &ilen, &dummy);
    if (!s.ok()) return s;
    s = ViewSpan(model, acc.sparse.values.bufferView, where + " sparse values", &vdata, &vlen, &dummy);
    if (!s.ok()) return s;
    const size_t ioff = static_cast<size_t>(std::max(acc.sparse.indices.byteOffset, 0));
    const size_t voff = static_cast<size_t>(std::max(acc.sparse.values.byteOffset, 0));
    if (ioff > ilen || n > (ilen - ioff) / ics || voff > vlen || n > (vlen - voff) / elem) {
      return Status::BadInput(where + ": sparse data runs past its bufferView");
    }
    for (size_t k = 0; k < n; ++k) {
      const size_t target =
          static_cast<size_t>(ReadComponent(idata + ioff + k * ics, acc.sparse.indices.componentType, false));
      if (target >= count) {
        return Status::BadInput(where + ": sparse index " + std::to_string(target) + " is out of range");
      }
      ptr[target] = vdata + voff + k * elem;
    }
  }
  for (size_t i = 0; i < count; ++i) fn(i, ptr[i]);
  return Status::Ok();
}

}  // namespace

size_t ElementSize(int type, int component_type) {
  const int cs = ComponentSize(component_type);
  const int n = ComponentCount(type);
  if (cs == 0 || n == 0) return 0;
  if ((type == TINYGLTF_TYPE_MAT2 || type == TINYGLTF_TYPE_MAT3) && cs < 4) {
    const int rows = type == TINYGLTF_TYPE_MAT2 ? 2 : 3;
    return rows * ((static_cast<size_t>(rows) * cs + 3) & ~size_t(3));
  }
  return static_cast<size_t>(cs) * n;
}

Status ReadAccessor(const tinygltf::Model& model, int index, const std::string& what, std::vector<double>* values,
                    int* components, size_t* count, ReadBudget* budget) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
    return Status::BadInput(what + ": accessor " + std::to_string(index) + " does not exist");
  }
  const tinygltf::Accessor& acc = model.accessors[index];
  const int n = ComponentCount(acc.type);
  *components = n;
  *count = acc.count;
  values->clear();
  // Do not trust the count before ForEachElement has checked it against the data.
  std::vector<double> out;
  Status s = ForEachElement(model, index, what, budget, [&](size_t i, const unsigned char* p) {
    if (i == 0) out.resize(acc.count * n);
    for (int c = 0; c < n; ++c) {
      out[i * n + c] =
          ReadComponent(p + ComponentOffset(acc.type, acc.componentType, c), acc.componentType, acc.normalized);
    }
  });
  if (!s.ok()) return s;
  *values = std::move(out);
  return Status::Ok();
}

Status AccessorBytes(const tinygltf::Model& model, int index, std::vector<unsigned char>* bytes, ReadBudget* budget) {
  const tinygltf::Accessor& acc = model.accessors[index];
  const size_t elem = ElementSize(acc.type, acc.componentType);
  bytes->clear();
  std::vector<unsigned char> out;
  Status s = ForEachElement(model, index, "accessor", budget, [&](size_t i, const unsigned char* p) {
    if (i == 0) out.resize(acc.count * elem);
    std::memcpy(out.data() + i * elem, p, elem);
  });
  if (!s.ok()) return s;
  *bytes = std::move(out);
  return Status::Ok();
}

ReadBudget::ReadBudget(size_t input_bytes)
    : input_bytes_(input_bytes),
      left_(kBase + std::min(input_bytes, (std::numeric_limits<size_t>::max() - kBase) / kPerByte) * kPerByte) {}

ReadBudget ReadBudget::ForModel(const tinygltf::Model& model, size_t json_bytes) {
  size_t bytes = json_bytes;
  for (const tinygltf::Buffer& b : model.buffers) bytes += b.data.size();
  return ReadBudget(bytes);
}

Status ReadBudget::Take(size_t n, const std::string& what) {
  if (n > left_) {
    return Status::BadInput(what + ": needs " + std::to_string(n) + " more values than a file of " +
                            std::to_string(input_bytes_) + " bytes can justify (" + std::to_string(left_) +
                            " left of " + std::to_string(kBase) + " + " + std::to_string(kPerByte) +
                            " per byte); the file claims far more data than it holds");
  }
  left_ -= n;
  return Status::Ok();
}

std::string NodeLabel(const tinygltf::Model& m, int n) {
  std::string s = "node " + std::to_string(n);
  if (!m.nodes[n].name.empty()) s += " '" + m.nodes[n].name + "'";
  return s;
}

Status NodeRest(const tinygltf::Model& m, int n, const std::string& file, Trs* trs, Warnings* warnings, int* non_unit) {
  *trs = Trs();
  const tinygltf::Node& node = m.nodes[n];
  if (node.matrix.size() == 16) {
    Eigen::Affine3d a;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) a.matrix()(r, c) = node.matrix[4 * c + r];
    if (!a.matrix().allFinite()) {
      return Status::BadInput(file + ": " + NodeLabel(m, n) + " has a non-finite matrix");
    }
    double residual = 0;
    *trs = Trs::FromAffine(a, &residual);
    const double scale = std::max(1.0, a.matrix().cwiseAbs().maxCoeff());
    if (residual > 1e-6 * scale && warnings) {
      warnings->push_back(file + ": " + NodeLabel(m, n) +
                          " has a matrix with shear, which glTF does not allow; its nearest "
                          "TRS is used");
    }
    return Status::Ok();
  }
  if (!node.matrix.empty()) {
    return Status::BadInput(file + ": " + NodeLabel(m, n) + " has a matrix of " + std::to_string(node.matrix.size()) +
                            " numbers");
  }
  if (node.translation.size() == 3) {
    trs->translation = Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]);
  } else if (!node.translation.empty()) {
    return Status::BadInput(file + ": " + NodeLabel(m, n) + " translation needs 3 numbers");
  }
  if (node.scale.size() == 3) {
    trs->scale = Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]);
  } else if (!node.scale.empty()) {
    return Status::BadInput(file + ": " + NodeLabel(m, n) + " scale needs 3 numbers");
  }
  if (node.rotation.size() == 4) {
    Eigen::Quaterniond q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    const double norm = q.norm();
    if (!(norm > 0) || !std::isfinite(norm)) {
      return Status::BadInput(file + ": " + NodeLabel(m, n) + " has a zero or non-finite rotation");
    }
    if (std::abs(norm - 1) > 1e-6 && non_unit) ++*non_unit;
    trs->rotation = q.normalized();
  } else if (!node.rotation.empty()) {
    return Status::BadInput(file + ": " + NodeLabel(m, n) + " rotation needs 4 numbers");
  }
  if (!trs->translation.allFinite() || !trs->scale.allFinite()) {
    return Status::BadInput(file + ": " + NodeLabel(m, n) + " has a non-finite transform");
  }
  return Status::Ok();
}

nlohmann::json ValueToJson(const tinygltf::Value& v) {
  if (v.IsObject()) {
    nlohmann::json o = nlohmann::json::object();
    for (const std::string& k : v.Keys()) o[k] = ValueToJson(v.Get(k));
    return o;
  }
  if (v.IsArray()) {
    nlohmann::json a = nlohmann::json::array();
    for (size_t i = 0; i < v.ArrayLen(); ++i) a.push_back(ValueToJson(v.Get(static_cast<int>(i))));
    return a;
  }
  if (v.IsBool()) return v.Get<bool>();
  if (v.IsInt()) return v.Get<int>();
  if (v.IsNumber()) return v.GetNumberAsDouble();
  if (v.IsString()) return v.Get<std::string>();
  return nullptr;
}

tinygltf::Value JsonToValue(const nlohmann::json& j) {
  if (j.is_object()) {
    tinygltf::Value::Object o;
    for (const auto& [k, v] : j.items()) o[k] = JsonToValue(v);
    return tinygltf::Value(std::move(o));
  }
  if (j.is_array()) {
    tinygltf::Value::Array a;
    for (const auto& v : j) a.push_back(JsonToValue(v));
    return tinygltf::Value(std::move(a));
  }
  if (j.is_boolean()) return tinygltf::Value(j.get<bool>());
  if (j.is_number_integer() && j.get<long long>() >= INT32_MIN && j.get<long long>() <= INT32_MAX) {
    return tinygltf::Value(static_cast<int>(j.get<long long>()));
  }
  if (j.is_number()) return tinygltf::Value(j.get<double>());
  if (j.is_string()) return tinygltf::Value(j.get<std::string>());
  return tinygltf::Value();
}

void SetNodeTrs(const Trs& t, tinygltf::Node* node) {
  node->matrix.clear();
  node->translation = {t.translation.x(), t.translation.y(), t.translation.z()};
  node->rotation = {t.rotation.x(), t.rotation.y(), t.rotation.z(), t.rotation.w()};
  node->scale = {t.scale.x(), t.scale.y(), t.scale.z()};
  if (t.translation.isZero(0)) node->translation.clear();
  if (t.rotation.coeffs() == Eigen::Quaterniond::Identity().coeffs()) node->rotation.clear();
  if (t.scale == Eigen::Vector3d::Ones()) node->scale.clear();
}

}  // namespace gltf_internal
}  // namespace skinfit
