#include "rt/thread_table.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

namespace cmn::rt {
namespace {

TEST(RtThreadTable, RowsMatchTheDesign) {
  const ThreadSpec& control = thread_spec(ThreadRole::kControl);
  EXPECT_EQ(control.policy, SchedPolicy::kFifo);
  EXPECT_EQ(control.priority, 80);
  EXPECT_EQ(control.period_ns, 10'000'000);  // 100 Hz
  const ThreadSpec& reader = thread_spec(ThreadRole::kDeviceReader);
  EXPECT_EQ(reader.policy, SchedPolicy::kFifo);
  EXPECT_EQ(reader.priority, 70);
  EXPECT_EQ(reader.period_ns, 0);  // event-driven
  for (ThreadRole role : {ThreadRole::kWorker, ThreadRole::kStatus, ThreadRole::kSupervisor, ThreadRole::kFilterHelper}) {
    EXPECT_EQ(thread_spec(role).policy, SchedPolicy::kOther) << thread_spec(role).name;
    EXPECT_EQ(thread_spec(role).priority, 0) << thread_spec(role).name;
  }
  EXPECT_EQ(thread_spec(ThreadRole::kSupervisor).period_ns, 200'000'000);  // 5 Hz
  EXPECT_EQ(max_fifo_priority(), 80);
}

TEST(RtThreadTable, NamesAreDistinctAndFitTheKernelLimit) {
  for (std::size_t i = 0; i < kThreadTable.size(); ++i) {
    EXPECT_LE(kThreadTable[i].name.size(), kMaxThreadNameChars);
    for (std::size_t j = i + 1; j < kThreadTable.size(); ++j) {
      EXPECT_NE(kThreadTable[i].name, kThreadTable[j].name);
    }
  }
}

// The unit file must let the process use the table's highest FIFO priority (DESIGN §3: the
// systemd limits mirror the table). systemd/ arrives with its own issue; until then there is
// nothing to compare.
TEST(RtThreadTable, SystemdUnitAllowsTheHighestPriority) {
  const std::filesystem::path dir = std::filesystem::path(CMN_SOURCE_DIR) / "systemd";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << "no systemd/ in this tree yet";
  const std::regex limit_line(R"(^\s*LimitRTPRIO\s*=\s*(\d+)\s*$)");
  int units = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".service") continue;
    ++units;
    std::ifstream in(entry.path());
    std::string line;
    int limit = -1;
    std::smatch m;
    while (std::getline(in, line)) {
      if (std::regex_match(line, m, limit_line)) limit = std::stoi(m[1].str());
    }
    EXPECT_GE(limit, max_fifo_priority())
        << entry.path() << " lacks LimitRTPRIO=" << max_fifo_priority();
  }
  if (units == 0) GTEST_SKIP() << "no .service file in systemd/ yet";
}

}  // namespace
}  // namespace cmn::rt
