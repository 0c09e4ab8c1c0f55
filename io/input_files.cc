#include "io/input_files.h"

#include <sys/stat.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace skinfit {

std::string FolderOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
}

Status RequireRegularFile(const std::string& path) {
  // The C library would read the path up to its first NUL: another file.
  if (path.find('\0') != std::string::npos) {
    return Status::BadInput(path.substr(0, path.find('\0')) + "...: the path holds a NUL character");
  }
  struct stat st;
  if (stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    return Status::BadInput(
        path + (S_ISDIR(st.st_mode) ? ": is a folder, not a file" : ": not a regular file (a pipe or a device)"));
  }
  return Status::Ok();
}

namespace {

std::atomic<uint64_t> g_text_limit{InputLimits().text_bytes};
std::atomic<uint64_t> g_binary_limit{InputLimits().binary_bytes};

// Opens a regular file and measures it, refusing one over `limit`.
Status OpenInput(const std::string& path, uint64_t limit, const char* kind, std::ifstream* in, uint64_t* size) {
  Status regular = RequireRegularFile(path);
  if (!regular.ok()) return regular;
  in->open(path, std::ios::binary);
  if (!*in) return Status::BadInput(path + ": cannot open (" + std::strerror(errno) + ")");
  in->seekg(0, std::ios::end);
  const std::streamoff end = in->tellg();
  in->seekg(0, std::ios::beg);
  if (end < 0) return Status::BadInput(path + ": cannot tell its size");
  *size = static_cast<uint64_t>(end);
  if (*size > limit) {
    return Status::BadInput(path + ": " + std::to_string(*size) + " bytes, over the " + std::to_string(limit >> 20) +
                            " MiB limit on " + kind + " inputs (--max-input-mb raises it)");
  }
  return Status::Ok();
}

}  // namespace

void SetInputLimits(const InputLimits& limits) {
  g_text_limit = limits.text_bytes;
  g_binary_limit = limits.binary_bytes;
}

InputLimits GetInputLimits() {
  InputLimits l;
  l.text_bytes = g_text_limit;
  l.binary_bytes = g_binary_limit;
  return l;
}

Status ReadFileToString(const std::string& path, std::string* contents, InputKind kind) {
  std::ifstream in;
  uint64_t size = 0;
  const bool text = kind == InputKind::kText;
  Status s = OpenInput(path, text ? g_text_limit.load() : g_binary_limit.load(), text ? "text" : "binary", &in, &size);
  if (!s.ok()) return s;
  std::string data(static_cast<size_t>(size), '\0');
  in.read(data.data(), static_cast<std::streamsize>(size));
  if (in.bad() || in.gcount() != static_cast<std::streamsize>(size)) return Status::BadInput(path + ": read error");
  *contents = std::move(data);
  return Status::Ok();
}

Status ReadFilePrefix(const std::string& path, size_t count, std::string* prefix, uint64_t* file_size) {
  std::ifstream in;
  Status s = OpenInput(path, g_binary_limit.load(), "binary", &in, file_size);
  if (!s.ok()) return s;
  const size_t n = static_cast<size_t>(std::min<uint64_t>(count, *file_size));
  prefix->assign(n, '\0');
  in.read(prefix->data(), static_cast<std::streamsize>(n));
  if (in.bad() || in.gcount() != static_cast<std::streamsize>(n)) return Status::BadInput(path + ": read error");
  return Status::Ok();
}

}  // namespace skinfit
