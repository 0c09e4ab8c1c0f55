#include "io/atomic_file.h"

#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <vector>

namespace skinfit {

namespace {

// The temporaries being written or staged, for the signal handler. Slots are
// claimed and released by the main thread (outputs are written from it) with
// the signals blocked; a slot's flag is a lock-free atomic set only once its
// name is complete, so a handler running on any thread reads whole names.
constexpr int kSlots = 16;
char g_in_flight[kSlots][PATH_MAX + 1];
std::atomic<int> g_slot_used[kSlots];
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void RemoveInFlightAndReraise(int sig) {
  for (int i = 0; i < kSlots; ++i) {
    if (g_slot_used[i].load()) unlink(g_in_flight[i]);
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

// Blocks SIGINT, SIGTERM and SIGHUP for its lifetime.
class SignalBlock {
 public:
  SignalBlock() {
    sigset_t block;
    sigemptyset(&block);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&block, sig);
    pthread_sigmask(SIG_BLOCK, &block, &old_);
  }
  ~SignalBlock() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }

 private:
  sigset_t old_;
};

// Call with the signals blocked. -1 when every slot is taken (the file is
// still written atomically; only a signal would leave it behind).
int ClaimSlot(const std::string& tmp) {
  if (tmp.size() > PATH_MAX) return -1;
  for (int i = 0; i < kSlots; ++i) {
    if (g_slot_used[i].load()) continue;
    std::memcpy(g_in_flight[i], tmp.c_str(), tmp.size() + 1);
    g_slot_used[i].store(1);
    return i;
  }
  return -1;
}

void ReleaseSlot(int slot) {
  if (slot >= 0) g_slot_used[slot].store(0);
}

// The host name with the characters that would break the name pattern
// replaced (no dots, no slashes).
std::string HostTag() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0 || host[0] == '\0') return "host";
  std::string tag(host);
  for (char& c : tag) {
    if (c == '.' || c == '/' || c == ' ') c = '-';
  }
  return tag;
}

// `full` less the process's umask: what open(2) and mkdir(2) would give.
mode_t UsualMode(mode_t full) {
  const mode_t mask = umask(0);
  umask(mask);
  return full & ~mask;
}

void SplitPath(const std::string& path, std::string* dir, std::string* base) {
  const size_t slash = path.find_last_of('/');
  *dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  *base = slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

std::string TemporaryTemplate(const std::string& path) {
  std::string dir, base;
  SplitPath(path, &dir, &base);
  return dir + "/." + base + ".tmp." + HostTag() + "." + std::to_string(getpid()) + ".XXXXXX";
}

int RemoveStaleTemporaries(const std::string& path) {
  namespace fs = std::filesystem;
  std::string dir, base;
  SplitPath(path, &dir, &base);
  const std::string prefix = "." + base + ".tmp." + HostTag() + ".";
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  std::vector<fs::path> stale;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    // PID, a dot, then the six characters mkstemp chose.
    const std::string rest = name.substr(prefix.size());
    const size_t dot = rest.find('.');
    if (dot == std::string::npos || dot == 0 || dot > 9 || rest.size() != dot + 7) continue;
    if (rest.find_first_not_of("0123456789") != dot) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(rest.substr(0, dot)));
    if (pid == getpid()) continue;
    if (kill(pid, 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to judge)
    stale.push_back(it->path());
  }
  int removed = 0;
  for (const fs::path& p : stale) {
    if (fs::remove_all(p, ec) > 0 && !ec) ++removed;
  }
  return removed;
}

Status MakeTemporaryFolder(const std::string& path, std::string* folder) {
  RemoveStaleTemporaries(path);
  const std::string tmpl = TemporaryTemplate(path);
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  if (!mkdtemp(name.data())) {
    return Status::WriteFailed(path + ": cannot create a folder next to it (" + std::strerror(errno) + ")");
  }
  chmod(name.data(), UsualMode(0777));  // mkdtemp creates 0700
  *folder = name.data();
  return Status::Ok();
}

void RemoveTemporaryFileOnSignals() {
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction action;
    std::memset(&action, 0, sizeof action);
    action.sa_handler = &RemoveInFlightAndReraise;
    sigemptyset(&action.sa_mask);
    sigaction(sig, &action, nullptr);
  }
}

OutputSet::~OutputSet() {
  SignalBlock blocked;
  for (const Staged& st : staged_) {
    unlink(st.tmp.c_str());
    ReleaseSlot(st.slot);
  }
}

void OutputSet::AddInput(const std::string& path) {
  struct stat st;
  if (path.empty() || stat(path.c_str(), &st) != 0) return;
  inputs_.push_back({path, {static_cast<unsigned long>(st.st_dev), static_cast<unsigned long>(st.st_ino)}});
}

Status OutputSet::Add(const std::string& path, std::string_view contents) {
  std::string dir, base;
  SplitPath(path, &dir, &base);
  if (base.empty()) return Status::WriteFailed(path + ": not a file name");
  if (path.find('\0') != std::string::npos) {
    return Status::BadInput(path.substr(0, path.find('\0')) + "...: the path holds a NUL character");
  }
  struct stat target;
  if (stat(path.c_str(), &target) == 0) {
    for (const auto& [input, id] : inputs_) {
      if (id.first == static_cast<unsigned long>(target.st_dev) && id.second == static_cast<unsigned long>(target.st_ino)) {
        return Status::BadInput(path + ": is an input of this run" + (input == path ? "" : " (" + input + ")") +
                                "; choose another output");
      }
    }
  }
  for (const Staged& st : staged_) {
    if (st.path == path) return Status::WriteFailed(path + ": is written twice by this run");
  }
  struct stat existing;
  if (stat(path.c_str(), &existing) == 0 && S_ISDIR(existing.st_mode)) {
    return Status::WriteFailed(path + ": is a folder");
  }
  RemoveStaleTemporaries(path);
  const std::string tmpl = TemporaryTemplate(path);
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  int fd, slot = -1, mkstemp_errno;
  {
    SignalBlock blocked;  // the file and its slot come into being together
    fd = mkstemp(name.data());
    mkstemp_errno = errno;
    if (fd >= 0) slot = ClaimSlot(name.data());
  }
  if (fd < 0) {
    return Status::WriteFailed(path + ": cannot create a file in '" + dir + "' (" + std::strerror(mkstemp_errno) + ")");
  }
  const std::string tmp(name.data());
  auto fail = [&](const char* what, int err) {
    if (fd >= 0) close(fd);
    SignalBlock blocked;
    unlink(tmp.c_str());
    ReleaseSlot(slot);
    return Status::WriteFailed(path + ": " + what + " (" + std::strerror(err) + ")");
  };
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail("write failed", errno);
    }
    written += static_cast<size_t>(n);
  }
  if (fsync(fd) != 0) return fail("fsync failed", errno);
  fchmod(fd, UsualMode(0666));  // mkstemp creates 0600
  const int closed = close(fd);
  fd = -1;
  if (closed != 0) return fail("close failed", errno);
  staged_.push_back({tmp, path, slot});
  return Status::Ok();
}

Status OutputSet::Commit() {
  // Signals stay blocked from each rename until the handler forgets the
  // name, so it never removes a file that is already in place.
  SignalBlock blocked;
  Status result = Status::Ok();
  for (const Staged& st : staged_) {
    if (result.ok() && rename(st.tmp.c_str(), st.path.c_str()) != 0) {
      result = Status::WriteFailed(st.path + ": cannot rename into place (" + std::strerror(errno) + ")");
    }
    if (!result.ok()) unlink(st.tmp.c_str());
    ReleaseSlot(st.slot);
  }
  staged_.clear();
  return result;
}

Status WriteFileAtomically(const std::string& path, std::string_view contents) {
  OutputSet out;
  Status s = out.Add(path, contents);
  return s.ok() ? out.Commit() : s;
}

}  // namespace skinfit
