// A parser's child process (io/isolated_call.h) and a batch job's lock
// (io/batch_files.h): what reaches the child (a job's time limit, SIGTERM)
// and what a second holder of a job's lock sees.
#include "io/isolated_call.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <thread>

#include "io/batch_files.h"

namespace skinfit {
namespace {

Status SleepThenAnswer(std::string* bytes) {
  std::this_thread::sleep_for(std::chrono::seconds(5));
  *bytes = "late";
  return Status::Ok();
}

TEST(IsolatedCall, AnswersAndErrorsComeBack) {
  std::string bytes;
  Status s = RunIsolated(
      [](std::string* out) {
        *out = std::string("a\0b", 3);
        return Status::Ok();
      },
      IsolationLimits(), "x.fbx", &bytes);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(bytes, std::string("a\0b", 3));
  s = RunIsolated([](std::string*) { return Status::BadInput("x.fbx: no mesh"); }, IsolationLimits(), "x.fbx", &bytes);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_EQ(s.message(), "x.fbx: no mesh");
}

// A stop request (batch's --max-seconds and SIGTERM) kills the child: the
// answer it would give after 5 s never comes.
TEST(IsolatedCall, TheStopRequestEndsTheChild) {
  int asked = 0;
  const ScopedIsolatedCallStop stop([&]() { return ++asked > 3; });
  std::string bytes;
  const Status s = RunIsolated(SleepThenAnswer, IsolationLimits(), "slow.fbx", &bytes);
  EXPECT_EQ(s.code(), StatusCode::kCancelled) << s.message();
  EXPECT_EQ(s.message(), "slow.fbx: reading it was stopped (the job's time limit, or SIGTERM)");
  EXPECT_TRUE(bytes.empty());
  EXPECT_EQ(asked, 4);
}

// Without a stop request the same call answers.
TEST(IsolatedCall, NoStopRequestOnceItsScopeEnds) {
  {
    const ScopedIsolatedCallStop stop([]() { return true; });
  }
  std::string bytes;
  const Status s = RunIsolated(
      [](std::string* out) {
        *out = "done";
        return Status::Ok();
      },
      IsolationLimits(), "x.fbx", &bytes);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(bytes, "done");
}

// SIGTERM to the child (a scheduler stops the task's process group) ends it
// by the default action, whatever handler this process has: Cancelled, not
// "the parser crashed".
TEST(IsolatedCall, SigtermInTheChildIsCancelled) {
  struct sigaction ignore {};
  ignore.sa_handler = SIG_IGN;
  struct sigaction previous {};
  sigaction(SIGTERM, &ignore, &previous);
  std::string bytes;
  const Status s = RunIsolated(
      [](std::string* out) {
        kill(getpid(), SIGTERM);
        *out = "survived";
        return Status::Ok();
      },
      IsolationLimits(), "x.fbx", &bytes);
  sigaction(SIGTERM, &previous, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kCancelled) << s.message();
  EXPECT_NE(s.message().find("x.fbx: its parser was stopped by signal 15"), std::string::npos) << s.message();
}

// A job's lock is held by one JobLock at a time (flock: per open file, so
// also within one process) and released when its holder ends.
TEST(JobLock, OneHolderAtATime) {
  std::string dir = (std::filesystem::temp_directory_path() / "skinfit_lock_XXXXXX").string();
  ASSERT_NE(mkdtemp(dir.data()), nullptr);
  const std::string path = dir + "/a.lock";
  bool busy = true;
  auto first = std::make_unique<JobLock>();
  ASSERT_TRUE(first->TryAcquire(path, &busy).ok());
  EXPECT_FALSE(busy);
  JobLock second;
  ASSERT_TRUE(second.TryAcquire(path, &busy).ok());
  EXPECT_TRUE(busy);
  first.reset();
  ASSERT_TRUE(second.TryAcquire(path, &busy).ok());
  EXPECT_FALSE(busy);
  const Status s = JobLock().TryAcquire("/nonexistent-dir/a.lock", &busy);
  EXPECT_EQ(s.code(), StatusCode::kWriteFailed);
  EXPECT_NE(s.message().find("/nonexistent-dir/a.lock: cannot open the job's lock"), std::string::npos);
  EXPECT_STREQ(ExitClass("busy"), "done");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace skinfit
