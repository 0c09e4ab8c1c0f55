#include "io/npy.h"

#include <cmath>
#include <cstdint>
#include <cstring>

#include "io/input_files.h"
#include "io/text_util.h"

namespace skinfit {

namespace {

// The value of `key` in the header's Python dict literal ("'descr': '<f4'"),
// as written; empty if absent.
std::string_view DictValue(std::string_view header, std::string_view key) {
  const std::string quoted = "'" + std::string(key) + "'";
  size_t at = header.find(quoted);
  if (at == std::string_view::npos) return {};
  at = header.find(':', at + quoted.size());
  if (at == std::string_view::npos) return {};
  ++at;
  while (at < header.size() && header[at] == ' ') ++at;
  size_t end = at;
  if (end < header.size() && header[end] == '(') {
    end = header.find(')', end);
    return end == std::string_view::npos ? std::string_view() : header.substr(at, end + 1 - at);
  }
  if (end < header.size() && header[end] == '\'') {
    end = header.find('\'', end + 1);
    return end == std::string_view::npos ? std::string_view() : header.substr(at, end + 1 - at);
  }
  while (end < header.size() && header[end] != ',' && header[end] != '}') ++end;
  return header.substr(at, end - at);
}

bool ParseShape(std::string_view text, std::vector<long long>* shape) {
  if (text.size() < 2 || text.front() != '(' || text.back() != ')') return false;
  text = text.substr(1, text.size() - 2);
  shape->clear();
  size_t at = 0;
  while (at < text.size()) {
    while (at < text.size() && (text[at] == ' ' || text[at] == ',')) ++at;
    if (at >= text.size()) break;
    size_t end = at;
    while (end < text.size() && text[end] != ',' && text[end] != ' ') ++end;
    int value = 0;
    if (!ParseInt(text.substr(at, end - at), &value) || value < 0) return false;
    shape->push_back(value);
    at = end;
  }
  return true;
}

// The header of a .npy file from its first bytes (`bytes`, the whole file
// or a prefix of it) and the file's size: everything but the data.
Status ParseNpyHeader(const std::string& bytes, uint64_t file_size, const std::string& path, NpyArray* out) {
  auto fail = [&](const std::string& what) { return Status::BadInput(path + ": " + what); };
  if (bytes.size() < 10 || std::memcmp(bytes.data(), "\x93NUMPY", 6) != 0) {
    return fail("not a .npy file (no \\x93NUMPY magic)");
  }
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len = 0, header_at = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | static_cast<size_t>(static_cast<unsigned char>(bytes[9])) << 8;
    header_at = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return fail("truncated header");
    for (int i = 0; i < 4; ++i) header_len |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    header_at = 12;
  } else {
    return fail(".npy version " + std::to_string(major) + " is not supported (1, 2 or 3)");
  }
  if (header_len > bytes.size() - header_at) {
    return fail(header_at + header_len > file_size ? "truncated header"
                                                   : "a header of " + std::to_string(header_len) +
                                                         " bytes (numpy writes less than 64 KiB)");
  }
  const std::string_view header(bytes.data() + header_at, header_len);
  // A Python dict literal, padded with spaces and a newline.
  {
    size_t end = header.size();
    while (end > 0 && (header[end - 1] == ' ' || header[end - 1] == '\n' || header[end - 1] == '\0')) --end;
    const size_t begin = header.find_first_not_of(' ');
    if (begin == std::string_view::npos || header[begin] != '{' || end == 0 || header[end - 1] != '}') {
      return fail("the header is not a dict literal ({...}): not a NumPy header");
    }
  }
  NpyArray a;
  const std::string_view descr = DictValue(header, "descr");
  if (descr == "'<f4'") {
    a.float32 = true;
  } else if (descr == "'<f8'") {
    a.float32 = false;
  } else {
    return fail("dtype " + (descr.empty() ? std::string("(none)") : std::string(descr)) +
                " is not supported: write little-endian float32 or float64 ('<f4', '<f8')");
  }
  const std::string_view order = DictValue(header, "fortran_order");
  if (order != "False") return fail("fortran_order must be False (write the array in C order)");
  if (!ParseShape(DictValue(header, "shape"), &a.shape)) return fail("the header has no readable 'shape'");
  const bool one = a.shape.size() == 2 && a.shape[1] == 3;
  const bool stacked = a.shape.size() == 3 && a.shape[2] == 3;
  if (!one && !stacked) {
    std::string text = "(";
    for (size_t i = 0; i < a.shape.size(); ++i) text += (i ? ", " : "") + std::to_string(a.shape[i]);
    return fail("shape " + text + ") is not (vertices, 3) or (targets, vertices, 3)");
  }
  a.data_offset = header_at + header_len;
  const size_t item = a.float32 ? 4 : 8;
  // Values the shape needs, without overflow (each dimension is below 2^31).
  const unsigned long long have = (file_size - std::min<uint64_t>(file_size, a.data_offset)) / item;
  unsigned long long values = 0;
  const bool too_many =
      __builtin_mul_overflow(static_cast<unsigned long long>(a.targets()),
                             static_cast<unsigned long long>(a.vertices()), &values) ||
      __builtin_mul_overflow(values, 3ULL, &values);
  if (too_many || have < values) {
    return fail("holds " + std::to_string(have) + " values, its shape needs " +
                (too_many ? std::string("more than 2^64") : std::to_string(values)) + " (truncated)");
  }
  *out = std::move(a);
  return Status::Ok();
}

}  // namespace

Status ParseNpy(std::string bytes, const std::string& path, NpyArray* out) {
  NpyArray a;
  Status s = ParseNpyHeader(bytes, bytes.size(), path, &a);
  if (!s.ok()) return s;
  a.bytes = std::move(bytes);
  *out = std::move(a);
  return Status::Ok();
}

Status ReadNpy(const std::string& path, NpyArray* out) {
  // The header first: a file that is not a .npy, or whose shape does not
  // match its size, is refused without reading the rest.
  std::string prefix;
  uint64_t size = 0;
  Status s = ReadFilePrefix(path, 65536 + 12, &prefix, &size);
  if (!s.ok()) return s;
  NpyArray header;
  s = ParseNpyHeader(prefix, size, path, &header);
  if (!s.ok()) return s;
  std::string bytes;
  s = ReadFileToString(path, &bytes, InputKind::kBinary);
  if (!s.ok()) return s;
  return ParseNpy(std::move(bytes), path, out);
}

Status NpyTarget(const NpyArray& a, const std::string& path, long long index, Eigen::Matrix3Xd* positions) {
  if (index < 0 || index >= a.targets()) {
    return Status::BadInput(path + ": target_index " + std::to_string(index) + " is out of range (the array holds " +
                            std::to_string(a.targets()) + " targets)");
  }
  const long long v_count = a.vertices();
  positions->resize(3, v_count);
  const size_t first = static_cast<size_t>(index) * v_count * 3;
  const char* base = a.bytes.data() + a.data_offset;
  double* out = positions->data();
  for (size_t i = 0; i < static_cast<size_t>(v_count) * 3; ++i) {
    if (a.float32) {
      float f;
      std::memcpy(&f, base + 4 * (first + i), 4);
      out[i] = f;
    } else {
      std::memcpy(&out[i], base + 8 * (first + i), 8);
    }
    if (!std::isfinite(out[i])) {
      return Status::BadInput(path + ": target " + std::to_string(index) + ", vertex " + std::to_string(i / 3) +
                              " is not finite");
    }
  }
  return Status::Ok();
}

std::string FormatNpy(const std::vector<Eigen::Matrix3Xd>& targets, bool float32, bool stacked) {
  const long long v_count = targets.empty() ? 0 : targets[0].cols();
  std::string shape = stacked ? "(" + std::to_string(targets.size()) + ", " + std::to_string(v_count) + ", 3)"
                              : "(" + std::to_string(v_count) + ", 3)";
  std::string header = "{'descr': '" + std::string(float32 ? "<f4" : "<f8") +
                       "', 'fortran_order': False, 'shape': " + shape + ", }";
  // Padded with spaces and a newline so that the data starts on 64 bytes.
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += static_cast<char>(1);
  out += static_cast<char>(0);
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  for (size_t t = 0; t < (stacked ? targets.size() : std::min<size_t>(1, targets.size())); ++t) {
    const Eigen::Matrix3Xd& p = targets[t];
    for (long long i = 0; i < p.size(); ++i) {
      if (float32) {
        const float f = static_cast<float>(p.data()[i]);
        out.append(reinterpret_cast<const char*>(&f), 4);
      } else {
        out.append(reinterpret_cast<const char*>(p.data() + i), 8);
      }
    }
  }
  return out;
}

}  // namespace skinfit
