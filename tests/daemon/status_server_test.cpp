// The status server over a real Unix socket, with a fake backend that records calls: every
// command's round trip, bad requests on a connection that stays usable, who may move the robot,
// many clients at once, slow and vanishing clients, the socket file, and socket activation.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <fcntl.h>
#include <grp.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "daemon/status/base64.hpp"
#include "daemon/status/peer_credentials.hpp"
#include "daemon/status/server.hpp"
#include "tests/support/fake_status_backend.hpp"
#include "tests/support/line_client.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn::status {
namespace {

namespace fs = std::filesystem;
using cmn::testing::FakeStatusBackend;
using cmn::testing::LineClient;
using nlohmann::json;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

StatusServerParams params_at(const fs::path& path) {
  StatusServerParams p;
  p.listen.path = path;
  p.listen.accept_activation = false;  // the test process has no systemd sockets
  return p;
}

// Polls `done` (a condition on the server's state) with short sleeps; false if it never holds.
template <class Done>
bool eventually(Done done) {
  for (int i = 0; i < 4000; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

class StatusServerTest : public ::testing::Test {
 protected:
  void start(StatusServerParams p) {
    server_ = std::make_unique<StatusServer>(std::move(p), backend_);
    server_->start();
  }
  void start() { start(params_at(sock_)); }

  cmn::testing::TempDir tmp_{"cmn_status_test"};
  fs::path sock_ = tmp_ / "cmnd.sock";
  FakeStatusBackend backend_;
  std::unique_ptr<StatusServer> server_;
};

TEST_F(StatusServerTest, StatusRepliesWithTheSnapshotWithoutBeliefUnlessAsked) {
  start();
  LineClient c(sock_);
  ASSERT_TRUE(c.connected());
  const json r = c.request(R"({"cmd": "status"})");
  ASSERT_TRUE(r.is_object()) << r;
  EXPECT_EQ(r["ok"], true);
  EXPECT_EQ(r["status"]["mode"], "exploring");
  EXPECT_EQ(r["status"]["estimate"], json({{"row", 2}, {"col", 3}, {"heading", "E"}}));
  EXPECT_EQ(r["status"]["goal"], json({{"row", 4}, {"col", 6}}));
  EXPECT_EQ(r["status"]["map"], json({{"rows", 6}, {"cols", 8}}));
  EXPECT_FALSE(r["status"].contains("belief"));

  const json b = c.request(R"({"cmd": "status", "belief": true})");
  ASSERT_EQ(b["ok"], true) << b;
  ASSERT_EQ(b["status"]["belief"].size(), 4u);
  EXPECT_EQ(b["status"]["belief"][0].size(), 48u);
  EXPECT_DOUBLE_EQ(b["status"]["belief"][0][2 * 8 + 3].get<double>(), 0.8125);
  EXPECT_EQ(b["status"]["map"]["cells"][2], "#...#..#");
  EXPECT_THAT(backend_.commands(), IsEmpty());
}

TEST_F(StatusServerTest, EveryMotionCommandReachesTheBackendInOrder) {
  start();
  LineClient c(sock_);
  EXPECT_EQ(c.request(R"({"cmd": "goal", "row": 3, "col": 2})"), json({{"ok", true}, {"goal", {{"row", 3}, {"col", 2}}}}));
  for (const char* cmd : {"pause", "resume", "stop", "relocalize"})
    EXPECT_EQ(c.call(json{{"cmd", cmd}}), json({{"ok", true}})) << cmd;
  EXPECT_THAT(backend_.commands(), ElementsAre("goal 3 2", "pause", "resume", "stop", "relocalize"));
}

TEST_F(StatusServerTest, GoalOutsideTheMapIsTheBackendsError) {
  start();
  LineClient c(sock_);
  const json r = c.request(R"({"cmd": "goal", "row": 40, "col": 3})");
  EXPECT_EQ(r["ok"], false);
  EXPECT_EQ(r["error"], "goal (40, 3) is outside the map");
  EXPECT_THAT(backend_.commands(), ElementsAre("goal 40 3"));
}

TEST_F(StatusServerTest, MetricsComeFromTheBackend) {
  start();
  LineClient c(sock_);
  EXPECT_EQ(c.request(R"({"cmd": "metrics"})"),
            json({{"ok", true}, {"metrics", {{"iterations", 42}, {"queue_rejections", 0}}}}));
}

TEST_F(StatusServerTest, BadRequestsGetAnErrorAndTheConnectionStaysUsable) {
  start();
  LineClient c(sock_);
  const std::pair<const char*, const char*> cases[] = {
      {R"({"cmd": "status")", "malformed JSON"},
      {"hello", "malformed JSON"},
      {R"([1, 2])", "must be a JSON object"},
      {"42", "must be a JSON object"},
      {R"({"command": "status"})", "missing string field \"cmd\""},
      {R"({"cmd": 7})", "missing string field \"cmd\""},
      {R"({"cmd": "fly"})", "unknown command \"fly\""},
      {R"({"cmd": "goal", "row": "3", "col": 2})", "\"row\" must be an integer"},
      {R"({"cmd": "goal", "row": 3.5, "col": 2})", "\"row\" must be an integer"},
      {R"({"cmd": "goal", "row": 3})", "missing field \"col\""},
      {R"({"cmd": "goal", "row": 3, "col": 99999999999})", "\"col\" is out of range"},
      {R"({"cmd": "status", "belief": "yes"})", "\"belief\" must be true or false"},
  };
  for (const auto& [line, why] : cases) {
    const json r = c.request(std::string(line));
    ASSERT_TRUE(r.is_object()) << line;
    EXPECT_EQ(r["ok"], false) << line;
    EXPECT_THAT(r.value("error", ""), HasSubstr(why)) << line;
    EXPECT_EQ(c.request(R"({"cmd": "status"})")["ok"], true) << "after " << line;
  }
  EXPECT_THAT(backend_.commands(), IsEmpty());
}

TEST_F(StatusServerTest, AnOversizeLineIsDiscardedWithAnErrorAndTheConnectionStaysUsable) {
  start();
  LineClient c(sock_);
  // A goal hidden at the end of a 100 KiB line must not be carried out.
  const std::string big = R"({"cmd": "goal", "row": 1, "col": 1, "pad": ")" + std::string(100 * 1024, 'x') + "\"}";
  ASSERT_TRUE(c.send_raw(big + "\n" + R"({"cmd": "pause"})" + "\n"));
  const json first = json::parse(c.read_line().value_or(""), nullptr, false);
  EXPECT_EQ(first["ok"], false);
  EXPECT_THAT(first.value("error", ""), HasSubstr("over 65536 bytes"));
  const json second = json::parse(c.read_line().value_or(""), nullptr, false);
  EXPECT_EQ(second, json({{"ok", true}}));
  EXPECT_THAT(backend_.commands(), ElementsAre("pause"));
}

TEST_F(StatusServerTest, PipelinedRequestsAreAnsweredInOrderWithTheirIds) {
  start();
  LineClient c(sock_);
  ASSERT_TRUE(c.send_raw("{\"cmd\": \"pause\", \"id\": 1}\n\n{\"cmd\": \"nope\", \"id\": \"b\"}\r\n{\"cmd\": \"resume\", \"id\": null}\n{\"cmd\": \"status\", \"id\": 2.5}\n{\"cmd\": \"pause\", \"id\": true}\n"));
  EXPECT_EQ(json::parse(c.read_line().value_or("")), json({{"ok", true}, {"id", 1}}));
  const json second = json::parse(c.read_line().value_or(""));
  EXPECT_EQ(second["id"], "b");
  EXPECT_EQ(second["ok"], false);
  EXPECT_EQ(json::parse(c.read_line().value_or("")), json({{"ok", true}, {"id", nullptr}}));
  EXPECT_EQ(json::parse(c.read_line().value_or(""))["id"], 2.5);
  EXPECT_EQ(json::parse(c.read_line().value_or("")), json({{"ok", true}, {"id", true}}));
}

TEST_F(StatusServerTest, AClientThatLeavesMidLineChangesNothing) {
  start();
  {
    LineClient c(sock_);
    ASSERT_TRUE(c.send_raw(R"({"cmd": "sto)"));
  }
  {
    LineClient c(sock_);
    ASSERT_TRUE(c.send_raw(R"({"cmd": "stop"})"));  // complete object, but no newline
  }
  LineClient c(sock_);
  EXPECT_EQ(c.request(R"({"cmd": "pause"})"), json({{"ok", true}}));
  EXPECT_THAT(backend_.commands(), ElementsAre("pause"));
}

TEST_F(StatusServerTest, FiftyConcurrentClientsAreAllAnswered) {
  StatusServerParams p = params_at(sock_);
  p.max_clients = 64;
  start(p);
  constexpr int kClients = 50, kRounds = 4;
  std::atomic<int> good{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kClients; ++t)
    threads.emplace_back([&, t] {
      LineClient c(sock_);
      if (!c.connected()) return;
      for (int i = 0; i < kRounds; ++i) {
        const json s = c.call(json{{"cmd", "status"}, {"id", t * 100 + i}});
        const json g = c.call(json{{"cmd", "goal"}, {"row", 1 + i}, {"col", t % 6 + 1}});
        if (s.value("ok", false) && s.value("id", -1) == t * 100 + i && s["status"]["iteration"] == 42 &&
            g.value("ok", false))
          good.fetch_add(1);
      }
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(good.load(), kClients * kRounds);
  EXPECT_EQ(backend_.commands().size(), static_cast<std::size_t>(kClients * kRounds));
  EXPECT_EQ(server_->counters().accepted, static_cast<std::uint64_t>(kClients));
}

TEST_F(StatusServerTest, PastMaxClientsANewConnectionGetsAClearErrorAndIsClosed) {
  StatusServerParams p = params_at(sock_);
  p.max_clients = 2;
  start(p);
  LineClient a(sock_), b(sock_);
  ASSERT_EQ(a.request(R"({"cmd": "status"})")["ok"], true);
  ASSERT_EQ(b.request(R"({"cmd": "status"})")["ok"], true);
  LineClient c(sock_);
  const json refused = json::parse(c.read_line().value_or(""), nullptr, false);
  EXPECT_EQ(refused["ok"], false);
  EXPECT_THAT(refused.value("error", ""), HasSubstr("too many clients"));
  EXPECT_FALSE(c.read_line().has_value());  // closed
  EXPECT_EQ(server_->counters().refused_full, 1u);
  a.close();
  // Once the server has seen `a` go, a new client is served again.
  EXPECT_TRUE(eventually([&] {
    LineClient d(sock_);
    return d.request(R"({"cmd": "status"})").value("ok", false);
  }));
}

TEST_F(StatusServerTest, AClientThatDoesNotReadItsRepliesIsDroppedAndOthersAreServed) {
  StatusServerParams p = params_at(sock_);
  p.max_output_bytes = 4096;
  start(p);
  LineClient slow(sock_);
  std::string burst;
  for (int i = 0; i < 4000; ++i) burst += "{\"cmd\": \"status\"}\n";
  slow.send_raw(burst);  // may fail part-way once the server drops it
  EXPECT_TRUE(eventually([&] { return server_->counters().dropped_slow == 1; }));
  LineClient other(sock_);
  EXPECT_EQ(other.request(R"({"cmd": "status"})")["ok"], true);
}

// ---- hostile clients: none of them may lock the others out ----

TEST_F(StatusServerTest, AnIdleConnectionIsClosedAfterTheIdleTimeoutWithAReason) {
  StatusServerParams p = params_at(sock_);
  p.idle_timeout_s = 0.2;
  start(p);
  LineClient idle(sock_);
  ASSERT_TRUE(idle.connected());
  const std::optional<std::string> why = idle.read_line();  // blocks until the server acts (20 s guard)
  ASSERT_TRUE(why.has_value()) << "the connection was not closed with a reason";
  EXPECT_THAT(*why, HasSubstr("idle"));
  EXPECT_FALSE(idle.read_line().has_value()) << "closed after the reason";
  EXPECT_EQ(server_->counters().closed_idle, 1u);
}

TEST_F(StatusServerTest, IdleConnectionsCannotLockEveryoneOut) {
  StatusServerParams p = params_at(sock_);
  p.max_clients = 4;
  p.idle_timeout_s = 0.3;
  start(p);
  std::vector<std::unique_ptr<LineClient>> squatters;
  for (int i = 0; i < 4; ++i) squatters.push_back(std::make_unique<LineClient>(sock_));
  EXPECT_TRUE(eventually([&] {
    LineClient c(sock_);
    const json r = c.request(R"({"cmd": "status"})");  // discarded when closed without a reply
    return r.is_object() && r.value("ok", false);
  }));
  EXPECT_GE(server_->counters().closed_idle, 4u);
}

TEST_F(StatusServerTest, AClientThatKeepsAskingOutlivesTheIdleTimeout) {
  StatusServerParams p = params_at(sock_);
  p.idle_timeout_s = 2.0;
  start(p);
  LineClient c(sock_);
  for (int i = 0; i < 60; ++i) {  // 3 s of requests, 50 ms apart: longer than the timeout
    ASSERT_EQ(c.request(R"({"cmd": "status"})")["ok"], true) << "request " << i;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(server_->counters().closed_idle, 0u);
}

// The status thread is held inside the hog's first request while a polite client's request
// arrives; after that the hog gets at most max_requests_per_wake per turn, so the polite request
// is answered long before the hog's 200.
TEST_F(StatusServerTest, APipeliningClientDoesNotHoldTheStatusThread) {
  StatusServerParams p = params_at(sock_);
  p.max_requests_per_wake = 4;
  start(p);
  LineClient hog(sock_), polite(sock_);
  ASSERT_EQ(polite.request(R"({"cmd": "status"})")["ok"], true);
  constexpr int kPipelined = 200;
  std::string pipeline;
  for (int i = 0; i < kPipelined; ++i) pipeline += "{\"cmd\": \"metrics\"}\n";
  backend_.hold_next("metrics");
  ASSERT_TRUE(hog.send_raw(pipeline));
  ASSERT_TRUE(backend_.wait_until_held());
  ASSERT_TRUE(polite.send_raw("{\"cmd\": \"pause\"}\n"));
  backend_.release();
  EXPECT_EQ(json::parse(polite.read_line().value_or("{}")), json({{"ok", true}}));
  const std::vector<std::string> calls = backend_.calls();
  const auto pause_at = std::find(calls.begin(), calls.end(), "pause");
  ASSERT_NE(pause_at, calls.end());
  const auto hog_before = std::count(calls.begin(), pause_at, "metrics");
  EXPECT_LE(hog_before, 3 * 4) << "the polite request waited for the hog's pipeline";
  for (int i = 0; i < kPipelined; ++i) ASSERT_TRUE(hog.read_line().has_value()) << "hog reply " << i;
}

// An operator's stop behind a pipeline of other work (its own client's, here) reaches the
// backend before that work: the robot is told at once; the reply still comes in its place.
TEST_F(StatusServerTest, AStopGoesAheadOfQueuedWork) {
  StatusServerParams p = params_at(sock_);
  p.max_requests_per_wake = 4;
  start(p);
  LineClient c(sock_);
  std::string pipeline;
  for (int i = 0; i < 50; ++i) pipeline += "{\"cmd\": \"metrics\"}\n";
  pipeline += "{\"cmd\": \"stop\", \"id\": 51}\n";
  ASSERT_TRUE(c.send_raw(pipeline));
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(c.read_line().has_value()) << "reply " << i;
  EXPECT_EQ(json::parse(c.read_line().value_or("{}")), json({{"ok", true}, {"id", 51}}));
  const std::vector<std::string> calls = backend_.calls();
  const auto first_stop = std::find(calls.begin(), calls.end(), "stop");
  ASSERT_NE(first_stop, calls.end());
  EXPECT_LE(std::count(calls.begin(), first_stop, "metrics"), 4) << "the stop waited for the pipeline";
}

TEST_F(StatusServerTest, SnapshotsPastAClientsRateCapGetARateLimitError) {
  StatusServerParams p = params_at(sock_);
  p.snapshots_per_client = {0.001, 2.0};  // two at once, then one per 1000 s: none back within the test
  p.snapshots_total = {1000.0, 1000.0};
  start(p);
  LineClient c(sock_);
  EXPECT_EQ(c.request(R"({"cmd": "snapshot"})")["ok"], true);
  EXPECT_EQ(c.request(R"({"cmd": "snapshot"})")["ok"], true);
  const json refused = c.request(R"({"cmd": "snapshot", "id": 3})");
  EXPECT_EQ(refused["ok"], false);
  EXPECT_THAT(refused.value("error", ""), HasSubstr("snapshot rate limit"));
  EXPECT_EQ(refused["id"], 3);
  EXPECT_EQ(c.request(R"({"cmd": "status"})")["ok"], true) << "other requests are not limited";
  EXPECT_EQ(server_->counters().snapshots_refused, 1u);
  LineClient other(sock_);
  EXPECT_EQ(other.request(R"({"cmd": "snapshot"})")["ok"], true) << "the cap is per client";
}

TEST_F(StatusServerTest, SnapshotsPastTheGlobalRateCapGetARateLimitError) {
  StatusServerParams p = params_at(sock_);
  p.snapshots_per_client = {1000.0, 1000.0};
  p.snapshots_total = {0.001, 3.0};
  start(p);
  LineClient a(sock_), b(sock_), c(sock_);
  EXPECT_EQ(a.request(R"({"cmd": "snapshot"})")["ok"], true);
  EXPECT_EQ(a.request(R"({"cmd": "snapshot"})")["ok"], true);
  EXPECT_EQ(b.request(R"({"cmd": "snapshot"})")["ok"], true);
  for (LineClient* late : {&b, &c}) {
    const json r = late->request(R"({"cmd": "snapshot"})");
    EXPECT_EQ(r["ok"], false);
    EXPECT_THAT(r.value("error", ""), HasSubstr("snapshot rate limit"));
  }
  EXPECT_EQ(server_->counters().snapshots_refused, 2u);
}

// Replies waiting for every client together are bounded: a client that asks and never reads is
// dropped once the total would pass the cap, long before its own (per-client) bound.
TEST_F(StatusServerTest, PastTheGlobalOutputCapTheBiggestConsumerIsDropped) {
  StatusServerParams p = params_at(sock_);
  p.max_output_bytes = 64u << 20;
  p.max_total_output_bytes = 1u << 20;
  p.max_requests_per_wake = 64;
  start(p);
  LineClient hog(sock_), other(sock_);
  ASSERT_EQ(other.request(R"({"cmd": "status"})")["ok"], true);
  std::string burst;
  for (int i = 0; i < 3000; ++i) burst += "{\"cmd\": \"status\", \"belief\": true}\n";
  hog.send_raw(burst);  // may fail part-way once the server drops it
  EXPECT_TRUE(eventually([&] { return server_->counters().dropped_output_cap == 1; }));
  EXPECT_EQ(other.request(R"({"cmd": "status"})")["ok"], true);
  EXPECT_EQ(server_->counters().dropped_slow, 0u);
}

// Only a scalar id is echoed: a nested one would be copied and dumped recursively (a 100000-deep
// array overflows the status thread's stack). The request is refused, not carried out.
TEST_F(StatusServerTest, ANonScalarIdIsAnErrorAndTheConnectionStaysUsable) {
  StatusServerParams p = params_at(sock_);
  p.max_request_bytes = 1u << 20;  // room for the deep one
  start(p);
  LineClient c(sock_);
  const std::string deep =
      R"({"cmd": "pause", "id": )" + std::string(100000, '[') + std::string(100000, ']') + "}";
  const json r = c.request(deep);
  ASSERT_TRUE(r.is_object()) << "no reply to the deep id";
  EXPECT_EQ(r["ok"], false);
  EXPECT_THAT(r.value("error", ""), HasSubstr("nested deeper than 32 levels"));
  EXPECT_FALSE(r.contains("id"));
  EXPECT_EQ(c.request(R"({"cmd": "status"})")["ok"], true);
  for (const std::string& id : {std::string("[3]"), std::string(R"({"a": 1})"), "\"" + std::string(300, 'x') + "\""}) {
    const json bad = c.request(R"({"cmd": "pause", "id": )" + id + "}");
    EXPECT_EQ(bad["ok"], false) << id;
    EXPECT_THAT(bad.value("error", ""), HasSubstr("\"id\"")) << id;
    EXPECT_FALSE(bad.contains("id")) << id;
  }
  EXPECT_EQ(c.request(R"({"cmd": "status"})")["ok"], true);
  EXPECT_THAT(backend_.commands(), IsEmpty()) << "a request with a bad id is not carried out";
}

TEST_F(StatusServerTest, StopReturnsWithClientsConnectedAndClosesThem) {
  start();
  LineClient a(sock_), b(sock_);
  ASSERT_EQ(a.request(R"({"cmd": "status"})")["ok"], true);
  server_->stop();
  EXPECT_FALSE(a.read_line().has_value());
  EXPECT_FALSE(b.read_line().has_value());
  server_.reset();
  EXPECT_FALSE(fs::exists(sock_)) << "the socket file goes with the server";
}

// The daemon never writes a file a client names (docs/DESIGN.md §6.4): any peer that can connect
// could otherwise create or replace any *.png the daemon may write.
TEST_F(StatusServerTest, SnapshotWithAPathIsRefusedAndWritesNothing) {
  start();
  LineClient c(sock_);
  const fs::path png = tmp_ / "belief.png";
  for (const json& path : {json(png.string()), json("relative.png"), json(5)}) {
    const json r = c.call(json{{"cmd", "snapshot"}, {"path", path}});
    EXPECT_EQ(r["ok"], false) << r;
    EXPECT_THAT(r.value("error", ""), HasSubstr("\"path\"")) << r;
    EXPECT_THAT(r.value("error", ""), HasSubstr("inline")) << r;
  }
  EXPECT_FALSE(fs::exists(png));
  EXPECT_FALSE(fs::exists(tmp_ / "relative.png"));
  EXPECT_EQ(c.request(R"({"cmd": "status"})")["ok"], true);
}

TEST_F(StatusServerTest, SnapshotWithoutPathCarriesThePngInTheReply) {
  start();
  LineClient c(sock_);
  const json r = c.request(R"({"cmd": "snapshot"})");
  ASSERT_EQ(r["ok"], true) << r;
  const auto bytes = base64_decode(r["png_base64"].get<std::string>());
  ASSERT_TRUE(bytes.has_value());
  EXPECT_EQ(r["bytes"], bytes->size());
  const cv::Mat img = cv::imdecode(*bytes, cv::IMREAD_COLOR);
  EXPECT_FALSE(img.empty());
}

TEST_F(StatusServerTest, SnapshotErrorsAreReplies) {
  StatusSnapshot no_map = cmn::testing::sample_snapshot();
  no_map.map.reset();
  backend_.set_snapshot(no_map);
  start();
  LineClient c(sock_);
  const json r = c.request(R"({"cmd": "snapshot"})");
  EXPECT_EQ(r["ok"], false);
  EXPECT_THAT(r.value("error", ""), HasSubstr("no map"));
}

// ---- the socket file ----

TEST_F(StatusServerTest, TheSocketFileIsMode0660AndOwnedByTheConfiguredGroup) {
  const std::optional<gid_t> dialout = lookup_group("dialout");
  StatusServerParams p = params_at(sock_);
  if (dialout && ::geteuid() == 0) p.group = "dialout";
  start(p);
  struct stat st{};
  ASSERT_EQ(::lstat(sock_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0660u);
  if (!p.group.empty()) {
    EXPECT_EQ(st.st_gid, *dialout);
  }
}

TEST_F(StatusServerTest, AStaleSocketFileIsReplaced) {
  {
    // A socket bound and closed without unlinking: what a crashed daemon leaves.
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, sock_.c_str(), sizeof addr.sun_path - 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    ::close(fd);
  }
  ASSERT_TRUE(fs::is_socket(sock_));
  start();
  LineClient c(sock_);
  EXPECT_EQ(c.request(R"({"cmd": "status"})")["ok"], true);
}

TEST_F(StatusServerTest, ALiveServerIsNotReplaced) {
  start();
  FakeStatusBackend other;
  try {
    StatusServer second(params_at(sock_), other);
    FAIL() << "a second server bound over a live one";
  } catch (const StatusSocketError& e) {
    EXPECT_THAT(e.what(), HasSubstr(sock_.string()));
    EXPECT_THAT(e.what(), HasSubstr("another server is listening"));
  }
  LineClient c(sock_);
  EXPECT_EQ(c.request(R"({"cmd": "status"})")["ok"], true);
}

TEST_F(StatusServerTest, AFileThatIsNotASocketIsLeftAlone) {
  std::ofstream(sock_) << "precious";
  EXPECT_THROW(start(), StatusSocketError);
  EXPECT_EQ(cmn::testing::slurp(sock_), "precious");
}

TEST_F(StatusServerTest, AMissingDirectoryIsAnErrorNamingIt) {
  try {
    start(params_at(tmp_ / "no_such_dir" / "cmnd.sock"));
    FAIL() << "bound in a missing directory";
  } catch (const StatusSocketError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no_such_dir"));
    EXPECT_THAT(e.what(), HasSubstr("No such file or directory"));
  }
  EXPECT_FALSE(fs::exists(tmp_ / "no_such_dir"));
}

// A developer's checkout has no group "cmn" (the package creates it): owner-only motion, with one
// line that says what to do, instead of a daemon that will not start.
TEST_F(StatusServerTest, AnUnknownGroupFallsBackToOwnerOnlyWithAWarning) {
  StatusServerParams p = params_at(sock_);
  p.group = "no-such-group-cmn";
  std::vector<std::string> warnings;
  p.on_warning = [&](const std::string& w) { warnings.push_back(w); };
  ASSERT_NO_THROW(start(p));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_THAT(warnings[0], HasSubstr("\"no-such-group-cmn\""));
  EXPECT_THAT(warnings[0], HasSubstr("groupadd no-such-group-cmn"));
  EXPECT_EQ(warnings[0].find('\n'), std::string::npos) << "one line";
  LineClient c(sock_);
  EXPECT_EQ(c.request(R"({"cmd": "pause"})"), json({{"ok", true}})) << "the daemon's own user may move the robot";
  EXPECT_THAT(backend_.commands(), ElementsAre("pause"));
}

TEST_F(StatusServerTest, AnEmptyGroupWarnsOfNothingAndLeavesTheSocketsGroupAlone) {
  StatusServerParams p = params_at(sock_);
  std::vector<std::string> warnings;
  p.on_warning = [&](const std::string& w) { warnings.push_back(w); };
  start(p);
  EXPECT_THAT(warnings, IsEmpty());
  struct stat st{};
  ASSERT_EQ(::lstat(sock_.c_str(), &st), 0);
  EXPECT_EQ(st.st_gid, ::getegid());
}

// sd_listen_fds: fds from 3, LISTEN_PID must be ours. Restores fd 3 afterwards.
TEST_F(StatusServerTest, SocketActivationUsesThePassedSocket) {
  const fs::path activated = tmp_ / "activated.sock";
  const int listener = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, activated.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(listener, 8), 0);
  const int saved3 = listener != 3 && ::fcntl(3, F_GETFD) >= 0 ? ::dup(3) : -1;
  if (listener != 3) {
    ASSERT_EQ(::dup2(listener, 3), 3);
    ::close(listener);
  }
  ::setenv("LISTEN_FDS", "1", 1);
  ::setenv("LISTEN_PID", std::to_string(::getpid()).c_str(), 1);

  StatusServerParams p = params_at(sock_);
  p.listen.accept_activation = true;
  start(p);
  EXPECT_TRUE(server_->activated());
  EXPECT_EQ(std::getenv("LISTEN_FDS"), nullptr) << "children must not take the socket for theirs";
  EXPECT_FALSE(fs::exists(sock_)) << "an activated server binds nothing itself";
  {
    LineClient c(activated);
    EXPECT_EQ(c.request(R"({"cmd": "status"})")["ok"], true);
  }
  server_.reset();  // closes fd 3
  EXPECT_TRUE(fs::exists(activated)) << "the activated socket belongs to systemd";
  if (saved3 >= 0) {
    ::dup2(saved3, 3);
    ::close(saved3);
  }
}

// ---- who may move the robot ----

struct PeerReplies {
  int exit_code = -1;
  std::vector<json> replies;
};

// Forks before the server thread starts (so the child is a copy of a single-threaded process),
// drops the child to uid nobody with `gid` and `groups`, and has it send `lines` once the parent
// has started the server. The child's replies come back through a pipe.
PeerReplies as_nobody(StatusServer& server, gid_t gid, std::vector<gid_t> groups, const std::vector<std::string>& lines) {
  int go[2], back[2];
  if (::pipe(go) != 0 || ::pipe(back) != 0) return {};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(go[1]);
    ::close(back[0]);
    if (::setgroups(groups.size(), groups.data()) != 0 || ::setgid(gid) != 0 || ::setuid(65534) != 0) ::_exit(3);
    char byte;
    if (::read(go[0], &byte, 1) != 1) ::_exit(4);
    LineClient c(server.path());
    if (!c.connected()) ::_exit(5);
    for (const std::string& l : lines) {
      c.send_raw(l + "\n");
      const std::string reply = c.read_line().value_or("{}") + "\n";
      if (::write(back[1], reply.data(), reply.size()) != static_cast<ssize_t>(reply.size())) ::_exit(6);
    }
    ::_exit(0);
  }
  ::close(go[0]);
  ::close(back[1]);
  server.start();
  (void)!::write(go[1], "g", 1);
  ::close(go[1]);
  std::string all;
  char buf[4096];
  for (ssize_t n; (n = ::read(back[0], buf, sizeof buf)) > 0;) all.append(buf, static_cast<std::size_t>(n));
  ::close(back[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  PeerReplies out;
  out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::size_t start = 0;
  for (std::size_t nl; (nl = all.find('\n', start)) != std::string::npos; start = nl + 1)
    out.replies.push_back(json::parse(all.substr(start, nl - start), nullptr, false));
  return out;
}

class StatusServerPeerTest : public StatusServerTest {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to run a client as another user";
    group_ = lookup_group("dialout");
    if (!group_) GTEST_SKIP() << "needs a group named dialout";
    StatusServerParams p = params_at(sock_);
    p.group = "dialout";
    server_ = std::make_unique<StatusServer>(p, backend_);
    // Anyone may connect here, so that the peer check is what refuses motion.
    fs::permissions(tmp_.path(), fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                                     fs::perms::others_read | fs::perms::others_exec);
    ::chmod(sock_.c_str(), 0666);
  }
  const std::vector<std::string> lines_ = {R"({"cmd": "status"})", R"({"cmd": "goal", "row": 1, "col": 1})",
                                           R"({"cmd": "stop"})", R"({"cmd": "metrics"})"};
  std::optional<gid_t> group_;
};

TEST_F(StatusServerPeerTest, AnOutsiderMayReadStatusButNotMoveTheRobot) {
  const PeerReplies r = as_nobody(*server_, 65534, {}, lines_);
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.replies.size(), 4u);
  EXPECT_EQ(r.replies[0]["ok"], true);
  EXPECT_EQ(r.replies[1]["ok"], false);
  EXPECT_THAT(r.replies[1].value("error", ""), HasSubstr("permission denied"));
  EXPECT_EQ(r.replies[2]["ok"], false);
  EXPECT_EQ(r.replies[3]["ok"], true);
  EXPECT_THAT(backend_.commands(), IsEmpty());
}

TEST_F(StatusServerPeerTest, APeerWhosePrimaryGroupIsTheGroupMayMoveTheRobot) {
  const PeerReplies r = as_nobody(*server_, *group_, {}, lines_);
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.replies.size(), 4u);
  EXPECT_EQ(r.replies[1]["ok"], true) << r.replies[1];
  EXPECT_THAT(backend_.commands(), ElementsAre("goal 1 1", "stop"));
}

TEST_F(StatusServerPeerTest, APeerWithTheGroupAsASupplementaryGroupMayMoveTheRobot) {
  const PeerReplies r = as_nobody(*server_, 65534, {*group_}, lines_);
  ASSERT_EQ(r.exit_code, 0);
  ASSERT_EQ(r.replies.size(), 4u);
  EXPECT_EQ(r.replies[2]["ok"], true) << r.replies[2];
  EXPECT_THAT(backend_.commands(), ElementsAre("goal 1 1", "stop"));
}

TEST(StatusMotionPolicy, RootOwnUserAndGroupMembersOnly) {
  const MotionPolicy policy(gid_t{20}, uid_t{999});
  EXPECT_TRUE(policy.allows({1, 0, 100, {}}));
  EXPECT_TRUE(policy.allows({1, 999, 100, {}}));
  EXPECT_TRUE(policy.allows({1, 1000, 20, {}}));
  EXPECT_TRUE(policy.allows({1, 1000, 100, {5, 20}}));
  EXPECT_FALSE(policy.allows({1, 1000, 100, {5, 21}}));
  const MotionPolicy no_group(std::nullopt, uid_t{999});
  EXPECT_FALSE(no_group.allows({1, 1000, 20, {20}}));
  EXPECT_TRUE(no_group.allows({1, 0, 20, {}}));
}

}  // namespace
}  // namespace cmn::status
