#include "python/py_common.h"

#include <cmath>
#include <sstream>

#include "io/helper_json.h"

namespace skinfit {
namespace python_module {

void Check(const Status& s) {
  if (!s.ok()) throw StatusError(s);
}

[[noreturn]] void BadArgument(const std::string& message) { throw StatusError(Status::BadInput(message)); }

// A float64 array of exactly `shape` (-1: any extent), or BadInput naming
// `name` and what it got.
Array Expect(py::handle value, const std::string& name, const std::vector<py::ssize_t>& shape) {
  Array a;
  try {
    a = py::cast<Array>(value);
  } catch (const py::cast_error&) {
    BadArgument(name + ": expected an array of numbers");
  }
  auto describe = [&](const py::array& x) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < x.ndim(); ++i) s += (i ? ", " : "") + std::to_string(x.shape(i));
    return s + (x.ndim() == 1 ? ",)" : ")");
  };
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || a.shape(i) == shape[i];
  if (!ok) {
    std::string want = "(";
    for (size_t i = 0; i < shape.size(); ++i)
      want += (i ? ", " : "") + (shape[i] < 0 ? std::string("n") : std::to_string(shape[i]));
    BadArgument(name + ": expected shape " + want + (shape.size() == 1 ? ",)" : ")") + ", got " + describe(a));
  }
  const double* d = a.data();
  for (py::ssize_t i = 0; i < a.size(); ++i)
    if (!std::isfinite(d[i])) BadArgument(name + ": element " + std::to_string(i) + " is not finite");
  return a;
}

std::vector<int> ExpectIndices(py::handle value, const std::string& name, const std::vector<py::ssize_t>& shape,
                               long long upper, std::vector<py::ssize_t>* got_shape) {
  // float64 holds every int32 index exactly, and shows an int64 beyond it
  // or a fraction as what it is.
  const Array a = Expect(value, name, shape);
  if (got_shape) got_shape->assign(a.shape(), a.shape() + a.ndim());
  std::vector<int> out(static_cast<size_t>(a.size()));
  const double* d = a.data();
  for (py::ssize_t i = 0; i < a.size(); ++i) {
    if (d[i] != std::floor(d[i]) || d[i] < 0 || d[i] >= static_cast<double>(upper)) {
      std::ostringstream m;
      m.precision(17);
      m << name << ": element " << i << " is " << d[i] << ", not an index from 0 to " << upper - 1;
      BadArgument(m.str());
    }
    out[static_cast<size_t>(i)] = static_cast<int>(d[i]);
  }
  return out;
}

long long IntArgument(py::handle value, const std::string& name, long long lo, long long hi) {
  if (!py::isinstance<py::int_>(value) || py::isinstance<py::bool_>(value)) {
    BadArgument(name + ": expected an integer, got " + std::string(py::str(py::type::of(value).attr("__name__"))));
  }
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(value.ptr(), &overflow);
  if (overflow != 0 || v < lo || v > hi) {
    BadArgument(name + ": " + std::string(py::str(value)) + " is out of range (" + std::to_string(lo) + " to " +
                std::to_string(hi) + ")");
  }
  return v;
}

Array Matrix3XToArray(const Eigen::Matrix3Xd& m) {
  Array out({static_cast<py::ssize_t>(m.cols()), static_cast<py::ssize_t>(3)});
  double* o = out.mutable_data();
  for (Eigen::Index v = 0; v < m.cols(); ++v)
    for (int c = 0; c < 3; ++c) o[3 * v + c] = m(c, v);
  return out;
}

Array AffinesToArray(const std::vector<Eigen::Affine3d>& m) {
  Array out({static_cast<py::ssize_t>(m.size()), static_cast<py::ssize_t>(4), static_cast<py::ssize_t>(4)});
  double* o = out.mutable_data();
  for (size_t j = 0; j < m.size(); ++j)
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) o[16 * j + 4 * r + c] = m[j].matrix()(r, c);
  return out;
}

std::vector<Eigen::Affine3d> ArrayToAffines(const Array& a, size_t first, size_t count) {
  std::vector<Eigen::Affine3d> out(count);
  const double* d = a.data() + 16 * first;
  for (size_t j = 0; j < count; ++j) {
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = d[16 * j + 4 * r + c];
    out[j].matrix() = m;
  }
  return out;
}

// A local 4x4 matrix as translation, rotation and scale (scale = column
// lengths; the rotation the nearest to what is left).
Trs MatrixToTrs(const Eigen::Matrix4d& m) {
  Trs t;
  t.translation = m.block<3, 1>(0, 3);
  Eigen::Matrix3d l = m.block<3, 3>(0, 0);
  for (int c = 0; c < 3; ++c) {
    t.scale[c] = l.col(c).norm();
    if (t.scale[c] > 0) l.col(c) /= t.scale[c];
  }
  if (l.determinant() < 0) {
    t.scale[0] = -t.scale[0];
    l.col(0) = -l.col(0);
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(l, Eigen::ComputeFullU | Eigen::ComputeFullV);
  t.rotation = Eigen::Quaterniond(svd.matrixU() * svd.matrixV().transpose()).normalized();
  return t;
}

py::object JsonToPython(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

// ---------------------------------------------------------------------------

py::tuple WeightsToArrays(const SkinWeights& w) {
  const py::ssize_t v = w.vertex_count(), k = w.max_influences();
  IntArray joints({v, k});
  Array weights({v, k});
  for (py::ssize_t i = 0; i < v; ++i)
    for (py::ssize_t s = 0; s < k; ++s) {
      joints.mutable_data()[k * i + s] = w.joints(s, i);
      weights.mutable_data()[k * i + s] = w.weights(s, i);
    }
  return py::make_tuple(joints, weights);
}

py::list HelpersToList(const Rig& rig) {
  py::list out;
  for (const HelperBone& h : rig.helpers) out.append(JsonToPython(HelperToJson(h, rig.skeleton)));
  return out;
}

// (E, J, 4, 4) local joint matrices of poses on `rig` (helpers completed).
Array LocalPoseArray(const Rig& rig, const std::vector<Pose>& poses) {
  const Skeleton& sk = rig.skeleton;
  Array out({static_cast<py::ssize_t>(poses.size()), static_cast<py::ssize_t>(sk.size()), static_cast<py::ssize_t>(4),
             static_cast<py::ssize_t>(4)});
  for (size_t i = 0; i < poses.size(); ++i) {
    const Pose p = rig.CompletePose(poses[i]);
    for (int j = 0; j < sk.size(); ++j) {
      const Eigen::Matrix4d mm = p.local[j].ToAffine().matrix();
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out.mutable_data()[((i * sk.size() + j) * 4 + r) * 4 + c] = mm(r, c);
    }
  }
  return out;
}

// A Python value as an option's value (pipeline/option_table.h): bool
// before int (a bool is an int in Python), a sequence as a list.
OptionValue ValueFromPython(py::handle v) {
  if (py::isinstance<py::bool_>(v)) return OptionValue::Bool(py::cast<bool>(v));
  if (py::isinstance<py::int_>(v)) {
    try {
      return OptionValue::Integer(py::cast<long long>(v));
    } catch (const py::cast_error&) {
      return OptionValue::Other(py::cast<std::string>(py::str(v)));  // beyond 64 bits
    }
  }
  if (py::isinstance<py::float_>(v)) return OptionValue::Number(py::cast<double>(v));
  if (py::isinstance<py::str>(v)) return OptionValue::Text(py::cast<std::string>(v));
  if (py::isinstance<py::sequence>(v)) {
    std::vector<OptionValue> items;
    for (auto item : v) items.push_back(ValueFromPython(item));
    return OptionValue::List(std::move(items));
  }
  return OptionValue::Other(py::cast<std::string>(py::repr(v)));
}

std::string KeywordList(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace python_module
}  // namespace skinfit
