#include "io/isolated_call.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <utility>

namespace skinfit {

namespace {

std::function<bool()>& StopRequest() {
  static std::function<bool()> stop;
  return stop;
}

bool WriteAll(int fd, const void* data, size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

void PutU64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

bool GetU64(const std::string& in, size_t* at, uint64_t* v) {
  if (*at + 8 > in.size()) return false;
  *v = 0;
  for (int i = 0; i < 8; ++i) *v |= static_cast<uint64_t>(static_cast<unsigned char>(in[*at + i])) << (8 * i);
  *at += 8;
  return true;
}

// Memory the child made its own (private dirty pages: what it allocated and
// what it wrote of the parent's copy), bytes; -1 when it cannot be read.
long long PrivateDirty(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/smaps_rollup");
  std::string key;
  long long kb = 0, total = -1;
  while (f >> key) {
    if (key == "Private_Dirty:" && f >> kb) total = (total < 0 ? 0 : total) + kb * 1024;
    f.ignore(1 << 20, '\n');
  }
  return total;
}

std::string Megabytes(long long bytes) {
  std::ostringstream s;
  s << std::llround(static_cast<double>(bytes) / (1 << 20)) << " MB";
  return s.str();
}

[[noreturn]] void RunChild(const std::function<Status(std::string*)>& work, const IsolationLimits& limits,
                           const std::string& what, int fd, pid_t parent) {
  // The child ends with its parent, and by the default action of the
  // signals that stop a task (not the parent's handlers: those remove the
  // parent's temporary files).
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (getppid() != parent) _exit(4);
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) signal(sig, SIG_DFL);
  if (limits.cpu_seconds > 0) {
    rlimit cpu;
    cpu.rlim_cur = static_cast<rlim_t>(std::ceil(limits.cpu_seconds));
    cpu.rlim_max = cpu.rlim_cur + 1;
    setrlimit(RLIMIT_CPU, &cpu);
  }
  std::string out;
  Status s;
  try {
    s = work(&out);
  } catch (const std::exception& e) {
    s = Status::BadInput(what + ": " + e.what());
  }
  std::string answer(1, s.ok() ? '\0' : '\1');
  PutU64(&answer, s.message().size());
  answer += s.message();
  PutU64(&answer, out.size());
  const bool sent = WriteAll(fd, answer.data(), answer.size()) && WriteAll(fd, out.data(), out.size());
  _exit(sent ? 0 : 3);
}

}  // namespace

ScopedIsolatedCallStop::ScopedIsolatedCallStop(std::function<bool()> stop) : previous_(std::move(StopRequest())) {
  StopRequest() = std::move(stop);
}

ScopedIsolatedCallStop::~ScopedIsolatedCallStop() { StopRequest() = std::move(previous_); }

std::string PackStrings(const std::vector<std::string>& parts) {
  std::string out;
  PutU64(&out, parts.size());
  for (const std::string& p : parts) {
    PutU64(&out, p.size());
    out += p;
  }
  return out;
}

bool UnpackStrings(const std::string& packed, std::vector<std::string>* parts) {
  size_t at = 0;
  uint64_t count = 0;
  if (!GetU64(packed, &at, &count) || count > packed.size()) return false;
  parts->clear();
  for (uint64_t i = 0; i < count; ++i) {
    uint64_t size = 0;
    if (!GetU64(packed, &at, &size) || size > packed.size() - at) return false;
    parts->push_back(packed.substr(at, size));
    at += size;
  }
  return at == packed.size();
}

Status RunIsolated(const std::function<Status(std::string* bytes)>& work, const IsolationLimits& limits,
                   const std::string& what, std::string* bytes) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return work(bytes);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return work(bytes);
  }
  if (pid == 0) {
    close(fds[0]);
    RunChild(work, limits, what, fds[1], parent);
  }
  close(fds[1]);
  std::string data;
  bool over_memory = false, stopped = false;
  const std::function<bool()>& stop = StopRequest();
  char chunk[1 << 16];
  for (;;) {
    if (stop && stop()) {
      stopped = true;
      kill(pid, SIGKILL);
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = poll(&p, 1, 20);
    if (ready < 0 && errno != EINTR) break;
    if (ready > 0) {
      const ssize_t n = read(fds[0], chunk, sizeof chunk);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;  // the child is done (or gone)
      data.append(chunk, static_cast<size_t>(n));
      continue;
    }
    if (limits.memory_bytes > 0 && PrivateDirty(pid) > limits.memory_bytes) {
      over_memory = true;
      kill(pid, SIGKILL);
    }
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (stopped) return Status::Cancelled(what + ": reading it was stopped (the job's time limit, or SIGTERM)");
  if (over_memory) {
    return Status::BadInput(what + ": the parser needed more than " + Megabytes(limits.memory_bytes) +
                            " of memory for it, the limit for a file of its size (docs/user_guide.md, \"Maya and "
                            "FBX\"); is the file damaged?");
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGTERM || sig == SIGINT || sig == SIGHUP) {
      return Status::Cancelled(what + ": its parser was stopped by signal " + std::to_string(sig) + " (" +
                               strsignal(sig) + ")");
    }
    if (sig == SIGXCPU || sig == SIGKILL) {
      std::ostringstream s;
      s << what << ": the parser took more than " << limits.cpu_seconds
        << " s of CPU time on it, the limit for a file of its size; is the file damaged?";
      return Status::BadInput(s.str());
    }
    return Status::BadInput(what + ": the parser crashed on it (signal " + std::to_string(sig) + ", " +
                            strsignal(sig) + "); is the file damaged?");
  }
  size_t at = 1;
  uint64_t message_size = 0, out_size = 0;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || data.empty() || !GetU64(data, &at, &message_size) ||
      message_size > data.size() - at) {
    return Status::BadInput(what + ": the parser stopped without an answer (exit code " +
                            std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + "); is the file damaged?");
  }
  const std::string message = data.substr(at, message_size);
  at += message_size;
  if (!GetU64(data, &at, &out_size) || out_size != data.size() - at) {
    return Status::BadInput(what + ": the parser's answer was cut short");
  }
  if (data[0] != '\0') return Status::BadInput(message);
  *bytes = data.substr(at);
  return Status::Ok();
}

}  // namespace skinfit
