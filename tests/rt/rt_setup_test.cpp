#include "rt/rt_setup.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <thread>

namespace cmn::rt {
namespace {

using ::testing::HasSubstr;

// Refuses or grants every call, and records what it was asked for.
class FakeRtSystem final : public RtSystem {
 public:
  explicit FakeRtSystem(int answer) : answer_(answer) {}
  int lock_all_memory() override {
    ++lock_calls;
    return answer_;
  }
  int set_scheduler(int policy, int priority) override {
    last_policy = policy;
    last_priority = priority;
    return answer_;
  }
  int set_affinity(int cpu) override {
    last_cpu = cpu;
    return answer_;
  }
  int set_name(const char* name) override {
    last_name = name;
    return answer_;
  }
  long rtprio_limit() override { return 0; }
  long long memlock_limit_bytes() override { return 8 << 20; }

  int lock_calls = 0;
  int last_policy = -1;
  int last_priority = -1;
  int last_cpu = -2;
  std::string last_name;

 private:
  int answer_;
};

TEST(RtSetup, RefusedPrivilegesAreReportedWithTheReasonNotThrown) {
  FakeRtSystem refuse(EPERM);
  RtReport report;
  ASSERT_NO_THROW(report = setup_process({.lock_memory = true, .stack_prefault_kib = 0}, refuse));
  ASSERT_NO_THROW(report.merge(apply_thread_spec(thread_spec(ThreadRole::kControl), refuse, 0)));
  EXPECT_FALSE(report.all_granted());
  EXPECT_EQ(refuse.last_policy, SCHED_FIFO);
  EXPECT_EQ(refuse.last_priority, 80);
  EXPECT_THAT(report.summary(),
              HasSubstr("SCHED_FIFO 80 for cmn-control: Operation not permitted (needs "
                        "CAP_SYS_NICE or RLIMIT_RTPRIO >= 80; RLIMIT_RTPRIO is 0)"));
  EXPECT_THAT(report.summary(), HasSubstr("mlockall: Operation not permitted (needs CAP_IPC_LOCK"));
  EXPECT_THAT(report.summary(), HasSubstr("thread name cmn-control: Operation not permitted"));
  EXPECT_THAT(report.summary(), HasSubstr("running without real-time guarantees"));
  EXPECT_EQ(report.summary().find('\n'), std::string::npos) << "one line for the log";
}

TEST(RtSetup, GrantedStepsAreListedAndTheSummarySaysSo) {
  FakeRtSystem grant(0);
  RtReport report = setup_process({.lock_memory = true, .stack_prefault_kib = 16}, grant);
  report.merge(apply_thread_spec(thread_spec(ThreadRole::kControl), grant, 16));
  EXPECT_TRUE(report.all_granted()) << report.summary();
  EXPECT_EQ(grant.lock_calls, 1);
  EXPECT_EQ(grant.last_name, "cmn-control");
  EXPECT_EQ(grant.last_cpu, -2) << "cpu -1 means any CPU: affinity is not touched";
  EXPECT_THAT(report.summary(), HasSubstr("real-time: all granted (mlockall, stack prefault 16 KiB "
                                          "for main, SCHED_FIFO 80 for cmn-control"));
}

TEST(RtSetup, OtherThreadsAreSetToSchedOtherExplicitly) {
  FakeRtSystem grant(0);
  const RtReport report = apply_thread_spec(thread_spec(ThreadRole::kWorker), grant, 0);
  EXPECT_EQ(grant.last_policy, SCHED_OTHER);  // not inherited from a FIFO creator
  EXPECT_EQ(grant.last_priority, 0);
  EXPECT_THAT(report.granted, ::testing::Contains(std::string("SCHED_OTHER for cmn-worker")));
}

TEST(RtSetup, AffinityIsAskedForAndAnImpossibleCpuIsReported) {
  FakeRtSystem grant(0);
  ThreadSpec pinned = thread_spec(ThreadRole::kControl);
  pinned.cpu = 1;
  EXPECT_TRUE(apply_thread_spec(pinned, grant, 0).all_granted());
  EXPECT_EQ(grant.last_cpu, 1);

  pinned.cpu = CPU_SETSIZE + 3;  // cannot even be put in a cpu_set_t
  grant.last_cpu = -2;
  const RtReport report = apply_thread_spec(pinned, grant, 0);
  EXPECT_EQ(grant.last_cpu, -2);
  EXPECT_THAT(report.summary(), HasSubstr("CPU 1027 for cmn-control: Invalid argument"));
}

TEST(RtSetup, LongNamesAreCutToTheKernelLimit) {
  FakeRtSystem grant(0);
  ThreadSpec spec = thread_spec(ThreadRole::kWorker);
  spec.name = "a-very-long-thread-name";
  (void)apply_thread_spec(spec, grant, 0);
  EXPECT_EQ(grant.last_name, "a-very-long-thr");
}

// The real calls, on a thread of its own so the test process keeps its policy. Whatever this
// sandbox allows, the report must tell the truth about it.
TEST(RtSetup, RealThreadSetupReportsWhatTheKernelDid) {
  RtReport report;
  int policy = -1;
  sched_param param{};
  char name[16] = {};
  std::thread t([&] {
    LinuxRtSystem system;
    report = apply_thread_spec(thread_spec(ThreadRole::kControl), system, 64);
    pthread_getschedparam(pthread_self(), &policy, &param);
    pthread_getname_np(pthread_self(), name, sizeof(name));
  });
  t.join();
  RecordProperty("summary", report.summary());
  std::printf("%s\n", report.summary().c_str());
  EXPECT_STREQ(name, "cmn-control");
  const bool fifo_granted =
      report.summary().find("SCHED_FIFO 80 for cmn-control:") == std::string::npos;
  EXPECT_EQ(policy == SCHED_FIFO && param.sched_priority == 80, fifo_granted) << report.summary();
}

TEST(RtSetup, PrefaultStopsShortOfTheEndOfASmallStack) {
  EXPECT_EQ(prefault_stack(32), 32u);  // the test's own thread has megabytes
  std::size_t touched_kib = 0;
  pthread_attr_t attr;
  ASSERT_EQ(pthread_attr_init(&attr), 0);
  ASSERT_EQ(pthread_attr_setstacksize(&attr, 512 * 1024), 0);
  pthread_t thread;
  auto body = [](void* arg) -> void* {
    *static_cast<std::size_t*>(arg) = prefault_stack(4096);  // asks for 4 MiB of a 512 KiB stack
    return nullptr;
  };
  ASSERT_EQ(pthread_create(&thread, &attr, body, &touched_kib), 0);
  pthread_join(thread, nullptr);
  pthread_attr_destroy(&attr);
  EXPECT_GT(touched_kib, 0u);
  EXPECT_LT(touched_kib, 512u);
}

// mlockall for real, in a child process so the test binary's memory stays unlocked. Not under
// the sanitizers: their shadow memory is terabytes of address space that mlockall would try to
// populate.
TEST(RtSetup, RealProcessSetupReportsAndNeverThrows) {
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "mlockall over sanitizer shadow memory";
#else
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(fds[0]);
    LinuxRtSystem system;
    std::string line;
    try {
      line = setup_process({.lock_memory = true, .stack_prefault_kib = 256}, system).summary();
    } catch (...) {
      line = "THREW";
    }
    const ssize_t n = write(fds[1], line.data(), line.size());
    _exit(n == static_cast<ssize_t>(line.size()) ? 0 : 1);
  }
  close(fds[1]);
  std::string line;
  char buf[512];
  for (ssize_t n; (n = read(fds[0], buf, sizeof(buf))) > 0;)
    line.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  std::printf("%s\n", line.c_str());
  EXPECT_THAT(line, HasSubstr("real-time: "));
  EXPECT_THAT(line, HasSubstr("mlockall"));
  EXPECT_THAT(line, HasSubstr("stack prefault 256 KiB for main"));
  EXPECT_THAT(line, ::testing::Not(HasSubstr("THREW")));
#endif
}

}  // namespace
}  // namespace cmn::rt
