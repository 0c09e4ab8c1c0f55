#include "io/atomic_file.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "io/input_files.h"
#include "io/messages.h"

namespace skinfit {
namespace {

namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "skinfit_atomic_XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::set<std::string> Entries() const {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.insert(e.path().filename().string());
    return names;
  }
  // A temporary of `base` as a process `pid` of host `host` would name it.
  std::string Temporary(const std::string& base, const std::string& host, long pid,
                        const std::string& random = "Ab12Cd") const {
    return "." + base + ".tmp." + host + "." + std::to_string(pid) + "." + random;
  }
  void Touch(const std::string& name) const { std::ofstream(dir_ + "/" + name) << "partial"; }

  std::string dir_;
};

// The pid of a process that has exited (and been reaped).
long DeadPid() {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  int status = 0;
  waitpid(child, &status, 0);
  return child;
}

TEST_F(AtomicFileTest, WritesAndReplacesWithNothingLeftBeside) {
  const std::string path = dir_ + "/out.glb";
  ASSERT_TRUE(WriteFileAtomically(path, "old").ok());
  ASSERT_TRUE(WriteFileAtomically(path, "new contents").ok());
  std::string text;
  ASSERT_TRUE(ReadFileToString(path, &text).ok());
  EXPECT_EQ(text, "new contents");
  EXPECT_EQ(Entries(), std::set<std::string>{"out.glb"});
  // The template names this host and process.
  const std::string tmpl = TemporaryTemplate(path);
  EXPECT_EQ(tmpl.rfind(dir_ + "/.out.glb.tmp.", 0), 0u) << tmpl;
  EXPECT_NE(tmpl.find("." + std::to_string(getpid()) + ".XXXXXX"), std::string::npos) << tmpl;
}

// What a run killed by SIGKILL leaves is removed by the next write of the same
// file; temporaries of live processes, of other hosts and of other files stay.
TEST_F(AtomicFileTest, TheNextWriteRemovesTemporariesOfDeadProcessesOnly) {
  const std::string path = dir_ + "/out.glb";
  const std::string tmpl = TemporaryTemplate(path);
  const std::string prefix = ".out.glb.tmp.";
  const std::string host =
      tmpl.substr(tmpl.find(prefix) + prefix.size(),
                  tmpl.rfind("." + std::to_string(getpid()) + ".") - (tmpl.find(prefix) + prefix.size()));
  const long dead = DeadPid();
  const std::string stale = Temporary("out.glb", host, dead);
  const std::string live = Temporary("out.glb", host, getppid());
  const std::string other_host = Temporary("out.glb", host + "-elsewhere", dead);
  const std::string other_file = Temporary("report.json", host, dead);
  for (const std::string& n : {stale, live, other_host, other_file}) Touch(n);
  // A staging folder (skinfit synth) of the dead process.
  fs::create_directory(dir_ + "/" + Temporary("out.glb", host, dead, "Zz99Yy"));
  Touch(Temporary("out.glb", host, dead, "Zz99Yy") + "/manifest.json");
  EXPECT_EQ(Entries().size(), 5u);
  ASSERT_TRUE(WriteFileAtomically(path, "x").ok());
  const std::set<std::string> after = Entries();
  EXPECT_EQ(after, (std::set<std::string>{"out.glb", live, other_host, other_file}));
  EXPECT_EQ(RemoveStaleTemporaries(dir_ + "/report.json"), 1);
}

// SIGTERM while the temporary is being written: the handler removes it and
// the process still dies of the signal. The parent signals as soon as the
// temporary appears (128 MB take long enough to write and fsync that it
// nearly always lands mid-write; if it lands after the rename, the complete
// file is there instead).
TEST_F(AtomicFileTest, ASignalDuringTheWriteRemovesTheTemporary) {
  const std::string path = dir_ + "/big.bin";
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    RemoveTemporaryFileOnSignals();
    const std::string contents(size_t(128) << 20, 'x');
    _exit(WriteFileAtomically(path, contents).ok() ? 0 : 1);
  }
  bool signalled = false;
  for (int i = 0; i < 20000 && !signalled; ++i) {
    for (const std::string& n : Entries()) {
      if (n.rfind(".big.bin.tmp.", 0) == 0) signalled = kill(child, SIGTERM) == 0;
    }
    if (!signalled) usleep(200);
  }
  int status = 0;
  waitpid(child, &status, 0);
  const std::set<std::string> after = Entries();
  if (!signalled) {  // the write finished before the parent saw it: nothing to test but the result
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    EXPECT_EQ(after, std::set<std::string>{"big.bin"});
    RecordProperty("killed_mid_write", "missed");
    return;
  }
  if (WIFSIGNALED(status)) {
    EXPECT_EQ(WTERMSIG(status), SIGTERM);
    EXPECT_TRUE(after.empty() || after == std::set<std::string>{"big.bin"}) << *after.begin();
    RecordProperty("killed_mid_write", after.empty() ? "yes" : "no");
  } else {
    EXPECT_EQ(after, std::set<std::string>{"big.bin"});
    RecordProperty("killed_mid_write", "no");
  }
  if (after.count("big.bin")) {
    EXPECT_EQ(fs::file_size(path), size_t(128) << 20);
  }
}

// The outputs of one run appear together or not at all.
TEST_F(AtomicFileTest, AnOutputSetCommitsAllOrNothing) {
  ASSERT_TRUE(WriteFileAtomically(dir_ + "/a.glb", "old a").ok());
  {
    OutputSet set;
    ASSERT_TRUE(set.Add(dir_ + "/a.glb", "new a").ok());
    ASSERT_TRUE(set.Add(dir_ + "/b.json", "new b").ok());
    EXPECT_EQ(set.Add(dir_ + "/b.json", "again").code(), StatusCode::kWriteFailed);
    Status s = set.Add(dir_ + "/missing/c.json", "c");
    EXPECT_EQ(s.code(), StatusCode::kWriteFailed);
    EXPECT_NE(s.message().find(dir_ + "/missing/c.json: cannot create a file in"), std::string::npos) << s.message();
    // The run gives up: nothing committed.
  }
  std::string text;
  ASSERT_TRUE(ReadFileToString(dir_ + "/a.glb", &text).ok());
  EXPECT_EQ(text, "old a");
  EXPECT_EQ(Entries(), std::set<std::string>{"a.glb"});
  OutputSet set;
  ASSERT_TRUE(set.Add(dir_ + "/a.glb", "new a").ok());
  ASSERT_TRUE(set.Add(dir_ + "/b.json", "new b").ok());
  EXPECT_EQ(Entries().size(), 3u);  // a.glb and two temporaries
  ASSERT_TRUE(set.Commit().ok());
  EXPECT_EQ(Entries(), (std::set<std::string>{"a.glb", "b.json"}));
  ASSERT_TRUE(ReadFileToString(dir_ + "/a.glb", &text).ok());
  EXPECT_EQ(text, "new a");
  ASSERT_TRUE(ReadFileToString(dir_ + "/b.json", &text).ok());
  EXPECT_EQ(text, "new b");
}

TEST_F(AtomicFileTest, FailuresNameThePathAndLeaveNothing) {
  const std::string missing = dir_ + "/no/such/folder/out.glb";
  Status s = WriteFileAtomically(missing, "x");
  EXPECT_EQ(s.code(), StatusCode::kWriteFailed);
  EXPECT_NE(s.message().find(missing + ": cannot create a file in"), std::string::npos) << s.message();
  fs::create_directory(dir_ + "/taken");
  Touch("taken/inside");
  s = WriteFileAtomically(dir_ + "/taken", "x");  // a folder is never replaced by a file
  EXPECT_EQ(s.code(), StatusCode::kWriteFailed);
  EXPECT_NE(s.message().find(dir_ + "/taken: is a folder"), std::string::npos) << s.message();
  EXPECT_EQ(Entries(), std::set<std::string>{"taken"});
}

// An output never replaces an input of the run: by the same path, a
// symbolic link or a hard link; an input that does not exist yet is no
// obstacle.
TEST_F(AtomicFileTest, AnOutputSetRefusesToWriteOverItsInputs) {
  Touch("rig.glb");
  fs::create_symlink(dir_ + "/rig.glb", dir_ + "/soft.glb");
  fs::create_hard_link(dir_ + "/rig.glb", dir_ + "/hard.glb");
  for (const char* out : {"rig.glb", "soft.glb", "hard.glb"}) {
    OutputSet outputs;
    outputs.AddInputs({dir_ + "/rig.glb", dir_ + "/missing.json"});
    const Status s = outputs.Add(dir_ + "/" + out, "new");
    EXPECT_EQ(s.code(), StatusCode::kBadInput) << out;
    EXPECT_NE(s.message().find(std::string(out) + ": is an input of this run"), std::string::npos) << s.message();
  }
  std::string text;
  ASSERT_TRUE(ReadFileToString(dir_ + "/rig.glb", &text).ok());
  EXPECT_EQ(text, "partial");
  OutputSet outputs;
  outputs.AddInputs({dir_ + "/rig.glb", dir_ + "/missing.json"});
  EXPECT_TRUE(outputs.Add(dir_ + "/missing.json", "{}").ok());
  EXPECT_TRUE(outputs.Add(dir_ + "/other.glb", "x").ok());
  EXPECT_TRUE(outputs.Commit().ok());
  // A path with a NUL would name another file to the C library.
  EXPECT_EQ(WriteFileAtomically(dir_ + "/a" + std::string(1, '\0') + "b", "x").code(), StatusCode::kBadInput);
  EXPECT_EQ(ReadFileToString(dir_ + "/rig.glb" + std::string(1, '\0') + "x", &text).code(), StatusCode::kBadInput);
}

// Inputs over the size limit are refused before they are read, naming the
// size, the limit and the flag; a prefix read measures the file.
TEST_F(AtomicFileTest, InputsOverTheSizeLimitAreRefusedBeforeReading) {
  const InputLimits saved = GetInputLimits();
  std::ofstream(dir_ + "/big.obj") << std::string(3 << 20, '#');
  InputLimits small;
  small.text_bytes = 1 << 20;
  small.binary_bytes = 2 << 20;
  SetInputLimits(small);
  std::string text;
  Status s = ReadFileToString(dir_ + "/big.obj", &text);
  EXPECT_NE(s.message().find("big.obj: 3145728 bytes, over the 1 MiB limit on text inputs (--max-input-mb raises it)"),
            std::string::npos)
      << s.message();
  s = ReadFileToString(dir_ + "/big.obj", &text, InputKind::kBinary);
  EXPECT_NE(s.message().find("over the 2 MiB limit on binary inputs"), std::string::npos) << s.message();
  SetInputLimits(saved);
  std::string prefix;
  uint64_t size = 0;
  ASSERT_TRUE(ReadFilePrefix(dir_ + "/big.obj", 12, &prefix, &size).ok());
  EXPECT_EQ(prefix, std::string(12, '#'));
  EXPECT_EQ(size, 3u << 20);
  EXPECT_TRUE(ReadFileToString(dir_ + "/big.obj", &text).ok());
  EXPECT_EQ(text.size(), 3u << 20);
}

TEST(NearestKnownTest, SuggestsTyposAndKeysWithSomethingAppended) {
  const std::vector<std::string> known = {"holdout", "examples", "max-influences", "rom"};
  EXPECT_EQ(NearestKnown("exmaples", known), " (did you mean 'examples'?)");
  EXPECT_EQ(NearestKnown("holdout_evry", known), " (did you mean 'holdout'?)");
  EXPECT_EQ(NearestKnown("max_influences", known), " (did you mean 'max-influences'?)");
  EXPECT_EQ(NearestKnown("Rom", known), " (did you mean 'rom'?)");
  EXPECT_EQ(NearestKnown("colour", known), "");
  EXPECT_EQ(NearestKnown(std::string(100, 'x'), known), "");
}

}  // namespace
}  // namespace skinfit
