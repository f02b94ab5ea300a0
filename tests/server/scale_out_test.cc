// Several posedb processes on one PostgreSQL database (issue 17): two API nodes that run no
// jobs (serve --workers 0) and a `posedb worker` that runs them, all real processes on the
// cluster scripts/test starts (POSEDB_TEST_POSTGRES_URL), in a schema of this test's own.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"
#include "core/png.h"
#include "storage/pg_store.h"
#include "tests/support/job_wait.h"
#include "tests/support/pg_sql.h"
#include "tests/support/server_process.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"
#include "tests/support/test_postgres.h"
#include "tests/vision/synthetic.h"

namespace posedb {
namespace {

using json = nlohmann::json;

// `posedb worker --db url --lease-s lease_s extra...`, its output in `log`; stopped by Stop().
class WorkerProcess {
 public:
  WorkerProcess(const std::string& url, const std::string& log, const char* lease_s = "15",
                const std::vector<std::string>& extra = {})
      : log_(log) {
    const std::string binary = testing::PosedbBinary();
    std::vector<std::string> args = {binary, "worker",         "--db", url,         "--workers",
                                     "1",    "--drop-threads", "1",    "--lease-s", lease_s};
    args.insert(args.end(), extra.begin(), extra.end());
    // Made before the fork, so that Log() finds it at once.
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      std::vector<char*> argv;
      for (std::string& arg : args) argv.push_back(arg.data());
      argv.push_back(nullptr);
      execv(binary.c_str(), argv.data());
      _exit(127);
    }
    close(fd);
  }
  ~WorkerProcess() {
    if (pid_ > 0) Stop();
  }
  // `signal` (SIGTERM: a drain), then the exit code (128 + signal when killed by one).
  int Stop(int signal = SIGTERM) {
    kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  std::string Log() const { return testing::ReadFileBytes(log_); }
  // Whether its log has `text` within `seconds`, looking every 20 ms.
  bool Logged(const std::string& text, double seconds) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (Log().find(text) == std::string::npos) {
      if (std::chrono::steady_clock::now() > until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return true;
  }

 private:
  std::string log_;
  pid_t pid_ = -1;
};

class ScaleOutTest : public ::testing::Test {
 protected:
  void SetUp() override {
    POSEDB_SKIP_WITHOUT_TEST_POSTGRES();
    base_url_ = testing::TestPostgresUrl();
    schema_ = storage::NewId("t");
    // The schema and its tables; the processes find them by the URL's search path.
    storage::PgOptions options;
    options.schema = schema_;
    auto store = storage::OpenPostgresStore(base_url_, options);
    ASSERT_TRUE(store.ok()) << store.status();
    url_ = base_url_ + (base_url_.find('?') == std::string::npos ? "?" : "&") +
           "options=-csearch_path%3D" + schema_;
  }
  void TearDown() override {
    if (!schema_.empty()) {
      EXPECT_TRUE(storage::DropPostgresSchema(base_url_, schema_).ok());
    }
  }

  // Runs SQL in the test's schema; the first value, or "".
  std::string Sql(const std::string& sql) { return testing::PgSql(base_url_, schema_, sql); }

  // Milliseconds from a job's queueing (its created_ms, stamped by the API node just before
  // the insert) to its claim (started_ms, stamped by the worker), both wall clocks of this host.
  int PickUpMs(const std::string& job_id) {
    return std::stoi(Sql("SELECT started_ms - created_ms FROM jobs WHERE id = '" + job_id + "'"));
  }

  // Queues a small drop test of `model_id` through `api`, waits for its end and returns its
  // pick-up time in ms (-1 when it did not succeed).
  int DropPickUpMs(httplib::Client& api, const std::string& model_id) {
    auto res = api.Post("/v1/models/" + model_id + "/drops", R"({"drops": 20, "seed": 1})",
                        "application/json");
    EXPECT_TRUE(res && res->status == 202) << (res ? res->body : "no answer");
    if (!res || res->status != 202) return -1;
    const std::string job_id = json::parse(res->body)["job"]["id"];
    const json done = testing::WaitForJob(api, job_id);
    EXPECT_EQ(done["state"], "succeeded") << done.dump();
    return done["state"] == "succeeded" ? PickUpMs(job_id) : -1;
  }

  // Uploads the hammer (a poses job of seconds) through `api`; the answer's model and job.
  json QueueHammer(httplib::Client& api) {
    const std::string slow =
        testing::ReadFileBytes(testing::CorpusMesh("odedstein-meshes/hammer.obj"));
    auto res = api.Post("/v1/models?name=hammer&format=obj", slow, "application/octet-stream");
    EXPECT_TRUE(res && res->status == 202) << (res ? res->body : "no answer");
    if (!res || res->status != 202) return {{"job", {{"id", ""}}}, {"model", {{"id", ""}}}};
    return json::parse(res->body);
  }

  // Uploads the L bracket through `api` and waits until its poses job succeeded; its model id.
  std::string ReadyBracket(httplib::Client& api) {
    auto res = api.Post("/v1/models?name=bracket&unit=mm",
                        testing::EncodeBinaryStl(testing::LBracket(50, 30, 5, 20)),
                        "application/octet-stream");
    EXPECT_TRUE(res && res->status == 202) << (res ? res->body : "no answer");
    if (!res || res->status != 202) return "";
    const json created = json::parse(res->body);
    const json done = testing::WaitForJob(api, created["job"]["id"]);
    EXPECT_EQ(done["state"], "succeeded") << done.dump();
    return created["model"]["id"];
  }

  testing::TempDir dir_;
  std::string base_url_;
  std::string schema_;
  std::string url_;
};

TEST_F(ScaleOutTest, AWorkerProcessRunsWhatOneApiNodeQueuedAndAnotherServesIt) {
  testing::ServerProcess node_a(url_, {"--workers", "0"});
  testing::ServerProcess node_b(url_, {"--workers", "0"});
  httplib::Client a("127.0.0.1", node_a.port());
  httplib::Client b("127.0.0.1", node_b.port());
  for (httplib::Client* client : {&a, &b}) client->set_read_timeout(60, 0);

  const std::string stl = testing::EncodeBinaryStl(testing::LBracket(50, 30, 5, 20));
  auto res = a.Post("/v1/models?name=bracket&unit=mm", stl, "application/octet-stream");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json created = json::parse(res->body);
  const std::string model_id = created["model"]["id"];
  const std::string job_id = created["job"]["id"];
  // Node B sees the upload at once; nobody runs it yet.
  res = b.Get("/v1/jobs/" + job_id);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(json::parse(res->body)["state"], "queued");

  WorkerProcess worker(url_, dir_.File("worker.log"));
  const json done = testing::WaitForJob(b, job_id);
  ASSERT_EQ(done["state"], "succeeded")
      << done.dump() << testing::ReadFileBytes(dir_.File("worker.log"));
  EXPECT_EQ(done["attempts"], 1);
  res = b.Get("/v1/models/" + model_id);
  ASSERT_TRUE(res);
  const json model = json::parse(res->body);
  EXPECT_EQ(model["status"], "ready");
  EXPECT_EQ(model["pose_count"], 5);
  // The original bytes went in through A and come out of B unchanged.
  res = b.Get("/v1/models/" + model_id + "/mesh");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_TRUE(res->body == stl) << res->body.size() << " bytes, not " << stl.size();
  // The worker drains and exits cleanly; the API nodes ran no job.
  EXPECT_EQ(worker.Stop(), 0);
  EXPECT_NE(testing::ReadFileBytes(dir_.File("worker.log")).find("succeeded"), std::string::npos);
  EXPECT_EQ(node_a.Log().find("succeeded"), std::string::npos);
  EXPECT_EQ(node_b.Log().find("succeeded"), std::string::npos);
}

// A worker process killed with SIGKILL in the middle of a poses job: its lease runs out, a
// second worker process requeues the job and runs it again (attempt 2), and the job ends
// succeeded once, its poses stored as its model counts them.
TEST_F(ScaleOutTest, AJobOfAWorkerKilledMidwayIsRunAgainByAnotherWorker) {
  testing::ServerProcess api(url_, {"--workers", "0"});
  httplib::Client client("127.0.0.1", api.port());
  client.set_read_timeout(60, 0);
  const json created = QueueHammer(client);
  const std::string job_id = created["job"]["id"];
  const std::string model_id = created["model"]["id"];

  WorkerProcess first(url_, dir_.File("first.log"), "2");
  const json running = testing::WaitForJob(client, job_id, {"running", "succeeded", "failed"});
  ASSERT_EQ(running["state"], "running") << running.dump();
  EXPECT_EQ(first.Stop(SIGKILL), 128 + SIGKILL);

  WorkerProcess second(url_, dir_.File("second.log"), "2");
  const json done = testing::WaitForJob(client, job_id);
  ASSERT_EQ(done["state"], "succeeded")
      << done.dump() << testing::ReadFileBytes(dir_.File("second.log"));
  EXPECT_EQ(done["attempts"], 2);
  EXPECT_EQ(done["failures"], 0);
  auto res = client.Get("/v1/models/" + model_id);
  ASSERT_TRUE(res);
  const json model = json::parse(res->body);
  EXPECT_EQ(model["status"], "ready");
  res = client.Get("/v1/models/" + model_id + "/poses");
  ASSERT_TRUE(res);
  EXPECT_EQ(json::parse(res->body)["poses"].size(), model["pose_count"].get<std::size_t>());
  EXPECT_GT(model["pose_count"].get<int>(), 0);
  EXPECT_EQ(second.Stop(), 0);
}

// Worker wake-ups by NOTIFY (issue 17): an idle worker process whose poll is 10 s starts the
// jobs another process queues within a fraction of a second; when the server ends its
// listening connection, the job queued in the gap (its notice heard by nobody) is started
// once the worker listens again (about 1 s), and the next ones as quickly as before.
TEST_F(ScaleOutTest, AnIdleWorkerStartsWhatAnotherProcessQueuesAtOnceAndAfterALostNotice) {
  testing::ServerProcess api(url_, {"--workers", "0"});
  httplib::Client client("127.0.0.1", api.port());
  client.set_read_timeout(60, 0);
  WorkerProcess worker(url_, dir_.File("worker.log"), "15", {"--poll-ms", "10000"});
  // The first job also waits for the worker's renderer: a warm-up, not measured.
  const std::string model_id = ReadyBracket(client);
  ASSERT_FALSE(model_id.empty());

  std::vector<int> pick_up_ms;
  for (int i = 0; i < 3; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the worker is idle again
    pick_up_ms.push_back(DropPickUpMs(client, model_id));
    std::printf("drop job %d started %d ms after it was queued\n", i, pick_up_ms.back());
  }
  for (int ms : pick_up_ms) {
    EXPECT_GE(ms, 0);
    EXPECT_LT(ms, 1000) << "the poll is 10 s: the notice did not wake the worker";
  }

  // The worker's listening connection ends; a job queued now sends a notice nobody hears.
  EXPECT_EQ(Sql("SELECT bool_and(pg_terminate_backend(pid)) FROM pg_stat_activity WHERE query = "
                "'LISTEN \"posedb.jobs:" +
                schema_ + "\"'"),
            "t");
  const int lost_ms = DropPickUpMs(client, model_id);
  std::printf("after the listener was ended: started %d ms after it was queued\n", lost_ms);
  EXPECT_GE(lost_ms, 0);
  EXPECT_LT(lost_ms, 5000) << "the poll is 10 s: the reconnection did not wake the worker";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const int again_ms = DropPickUpMs(client, model_id);
  std::printf("listening again: started %d ms after it was queued\n", again_ms);
  EXPECT_GE(again_ms, 0);
  EXPECT_LT(again_ms, 1000);
  EXPECT_EQ(worker.Stop(), 0) << worker.Log();
}

// One maintenance leader (issue 17): of two worker processes exactly one holds the advisory
// lock and rescues expired leases. The leader, killed with SIGKILL in the middle of a job, is
// succeeded by the other, which rescues that job once its lease ran out and runs it to success
// (attempt 2).
TEST_F(ScaleOutTest, TheMaintenanceLeaderKilledMidJobIsSucceededByTheOtherWorker) {
  const std::string lock =
      "SELECT COUNT(*) FROM pg_locks WHERE locktype = 'advisory' AND granted "
      "AND objid = hashtext('posedb.maintenance:" +
      schema_ + "')::oid";
  WorkerProcess leader(url_, dir_.File("leader.log"), "2");
  ASSERT_TRUE(leader.Logged("took the maintenance leadership", 20)) << leader.Log();
  // An API node may lead too (it rescues jobs as well as a worker): this one starts after the
  // leader, and asks every 12 s (a fifth of its lease), the other worker every 0.4 s.
  testing::ServerProcess api(url_, {"--workers", "0", "--lease-s", "60"});
  httplib::Client client("127.0.0.1", api.port());
  client.set_read_timeout(60, 0);
  const std::string job_id = QueueHammer(client)["job"]["id"];
  const json running = testing::WaitForJob(client, job_id, {"running", "succeeded", "failed"});
  ASSERT_EQ(running["state"], "running") << running.dump();

  WorkerProcess other(url_, dir_.File("other.log"), "2");
  ASSERT_TRUE(other.Logged("worker running", 20)) << other.Log();
  // Heartbeats every 0.4 s: by now the other has asked for the lead at least twice.
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  EXPECT_EQ(Sql(lock), "1");
  EXPECT_EQ(other.Log().find("took the maintenance leadership"), std::string::npos) << other.Log();

  EXPECT_EQ(leader.Stop(SIGKILL), 128 + SIGKILL);
  EXPECT_TRUE(other.Logged("took the maintenance leadership", 10)) << other.Log();
  const json done = testing::WaitForJob(client, job_id);
  ASSERT_EQ(done["state"], "succeeded") << done.dump() << other.Log();
  EXPECT_EQ(done["attempts"], 2);
  EXPECT_NE(other.Log().find("requeued 1 jobs with expired leases"), std::string::npos)
      << other.Log();
  EXPECT_EQ(api.Log().find("took the maintenance leadership"), std::string::npos) << api.Log();
  EXPECT_EQ(Sql(lock), "1");
  EXPECT_EQ(other.Stop(), 0);
}

// The answers of a server that a migrated copy must give byte for byte: a model, its poses,
// its upload, every picture of every pose, its drop test, its jobs, the cameras, the keys.
std::vector<std::string> Responses(httplib::Client& client, const std::string& model_id,
                                   const std::string& drop_id) {
  std::vector<std::string> paths = {"/v1/models/" + model_id,
                                    "/v1/models/" + model_id + "/poses",
                                    "/v1/models/" + model_id + "/mesh",
                                    "/v1/models/" + model_id + "/drops",
                                    "/v1/drops/" + drop_id,
                                    "/v1/jobs?model_id=" + model_id,
                                    "/v1/cameras",
                                    "/v1/keys"};
  // The upload at its content address too (the blob table copied, PostgreSQL serving it).
  auto model = client.Get("/v1/models/" + model_id);
  EXPECT_TRUE(model && model->status == 200);
  if (model && model->status == 200) {
    paths.push_back("/v1/blobs/" + json::parse(model->body)["sha256"].get<std::string>());
  }
  auto poses = client.Get("/v1/models/" + model_id + "/poses");
  EXPECT_TRUE(poses && poses->status == 200);
  if (poses && poses->status == 200) {
    const json listed = json::parse(poses->body);
    for (const json& pose : listed["poses"]) {
      for (const auto& [kind, href] : pose["images"].items()) paths.push_back(href);
    }
  }
  std::vector<std::string> bodies;
  for (const std::string& path : paths) {
    auto res = client.Get(path);
    bodies.push_back(path + " " + (res ? std::to_string(res->status) + "\n" + res->body : "none"));
  }
  return bodies;
}

// posedb migrate (issue 17): a SQLite database made by a real server (an upload whose poses
// job ran, a drop test, a camera, an API key) copied into PostgreSQL; a server on PostgreSQL
// then answers every read of it byte for byte as the SQLite server did. A second copy into the
// full target is refused with one line, and --replace copies again.
TEST_F(ScaleOutTest, ASqliteDatabaseMigratedToPostgresIsServedByteForByte) {
  const std::string file = dir_.File("posedb.sqlite");
  std::vector<std::string> before;
  {
    testing::ServerProcess sqlite_server(file, {"--workers", "1", "--drop-threads", "1"});
    httplib::Client client("127.0.0.1", sqlite_server.port());
    client.set_read_timeout(60, 0);
    const std::string model_id = ReadyBracket(client);
    ASSERT_FALSE(model_id.empty());
    auto res = client.Post("/v1/models/" + model_id + "/drops", R"({"drops": 20, "seed": 1})",
                           "application/json");
    ASSERT_TRUE(res && res->status == 202);
    const json dropped = testing::WaitForJob(client, json::parse(res->body)["job"]["id"]);
    ASSERT_EQ(dropped["state"], "succeeded") << dropped.dump();
    const std::string drop_id = dropped["result"]["drop_id"];
    const json camera = {{"id", "cell-1"}, {"mm_per_px", 0.25}, {"origin_px", {320.0, 240.0}}};
    res = client.Post("/v1/cameras", camera.dump(), "application/json");
    ASSERT_TRUE(res && res->status == 201);
    before = Responses(client, model_id, drop_id);
    before.insert(before.begin(), model_id + " " + drop_id);
    EXPECT_EQ(sqlite_server.Stop(SIGTERM), 0);
  }
  const auto key = testing::RunCommand(
      {testing::PosedbBinary(), "keys", "add", "--db", file, "--role", "admin", "--name", "ops"});
  ASSERT_EQ(key.exit_code, 0) << key.err;

  const auto migrated =
      testing::RunCommand({testing::PosedbBinary(), "migrate", "--from", file, "--to", url_});
  ASSERT_EQ(migrated.exit_code, 0) << migrated.err;
  EXPECT_NE(migrated.out.find("counts and hashes match"), std::string::npos) << migrated.out;
  EXPECT_NE(migrated.out.find("api_keys                   1 rows"), std::string::npos)
      << migrated.out;
  EXPECT_NE(migrated.out.find("blobs "), std::string::npos) << migrated.out;
  const auto refused =
      testing::RunCommand({testing::PosedbBinary(), "migrate", "--from", file, "--to", url_});
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_EQ(testing::LineCount(refused.err), 1) << refused.err;
  EXPECT_NE(refused.err.find("--replace"), std::string::npos) << refused.err;
  const auto missing = testing::RunCommand(
      {testing::PosedbBinary(), "migrate", "--from", dir_.File("none.sqlite"), "--to", url_});
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_EQ(testing::LineCount(missing.err), 1) << missing.err;
  EXPECT_NE(missing.err.find("no SQLite database at"), std::string::npos) << missing.err;
  const auto replaced = testing::RunCommand(
      {testing::PosedbBinary(), "migrate", "--from", file, "--to", url_, "--replace"});
  ASSERT_EQ(replaced.exit_code, 0) << replaced.err;
  EXPECT_EQ(replaced.out, migrated.out);

  // The key was added after the SQLite server's answers were taken: the PostgreSQL server's
  // list has it, as the SQLite file does now; the rest is compared as it was.
  testing::ServerProcess pg_server(url_, {"--workers", "0"});
  httplib::Client client("127.0.0.1", pg_server.port());
  const std::string ids = before.front();
  const std::string model_id = ids.substr(0, ids.find(' '));
  const std::string drop_id = ids.substr(ids.find(' ') + 1);
  std::vector<std::string> after = Responses(client, model_id, drop_id);
  ASSERT_EQ(after.size() + 1, before.size());
  for (std::size_t i = 0; i < after.size(); ++i) {
    if (after[i].rfind("/v1/keys ", 0) == 0) {
      EXPECT_NE(after[i].find("\"ops\""), std::string::npos) << after[i];
      continue;
    }
    EXPECT_TRUE(after[i] == before[i + 1]) << after[i].substr(0, 300) << "\n  was\n"
                                           << before[i + 1].substr(0, 300);
  }
  std::printf("%zu answers compared\n", after.size());
  EXPECT_GT(after.size(), 20u) << "the poses' pictures were not all compared";
}

// A camera's frame of the 50 x 30 L bracket lying on an L-shaped face, 640 x 480 at 0.25 mm per
// px, its rest origin at (x_mm, y_mm).
std::string BracketFramePng(double x_mm, double y_mm) {
  const testing::RenderedPart part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  int flat = -1;
  for (size_t i = 0; i < part.pose_renders.size() && flat < 0; ++i) {
    const auto& render = part.pose_renders[i];
    int covered = 0;
    for (auto v : render.mask.pixels) covered += v != 0;
    if (std::abs(covered / (render.px_per_mm * render.px_per_mm) - 375) < 5) {
      flat = static_cast<int>(i);
    }
  }
  EXPECT_GE(flat, 0) << "no flat pose";
  testing::FrameStyle style;
  style.noise_sigma = 2;
  const auto camera = testing::ScaleCamera(0.25, 640, 480);
  const auto frame = testing::SynthesizeFrame(640, 480, camera, part,
                                              {{std::max(flat, 0), x_mm, y_mm, 0.6, 1}}, style, 7);
  return *core::EncodePng(frame);
}

// Seconds until node's match of `png` on cell-1 answers one part whose x lies within 0.5 mm of
// `x_mm`, asking every 20 ms for at most 20 s; the answer's x in *x_out.
double SecondsUntilMatched(httplib::Client& node, const std::string& png, double x_mm,
                           double* x_out) {
  const auto start = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  while (elapsed() < 20) {
    auto res = node.Post("/v1/match?camera=cell-1", png, "image/png");
    if (res && res->status == 200) {
      const json answer = json::parse(res->body);
      if (answer["parts"].size() == 1) {
        *x_out = answer["parts"][0]["x_mm"].get<double>();
        if (std::abs(*x_out - x_mm) < 0.5) return elapsed();
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return elapsed();
}

// Issue 17: a model uploaded through one API node, and a camera recalibrated there, reach the
// matches of another node that has its match cache open already, by NOTIFY, without a restart,
// within the issue's 1 s (measured: 13 to 15 ms), where the poll that stays as the fallback
// takes up to 5 s.
TEST_F(ScaleOutTest, AModelAndACameraChangedOnOneNodeAreMatchedOnAnotherAtOnce) {
  testing::ServerProcess node_a(url_, {"--workers", "0"});
  testing::ServerProcess node_b(url_, {"--workers", "0"});
  httplib::Client a("127.0.0.1", node_a.port());
  httplib::Client b("127.0.0.1", node_b.port());
  for (httplib::Client* client : {&a, &b}) client->set_read_timeout(60, 0);
  const json camera = {{"id", "cell-1"}, {"mm_per_px", 0.25}, {"origin_px", {320.0, 240.0}}};
  auto res = a.Post("/v1/cameras", camera.dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 201) << res->body;
  const std::string png = BracketFramePng(12.5, -7.25);
  // Node B matches before the model exists: its cache is open and finds nothing.
  res = b.Post("/v1/match?camera=cell-1", png, "image/png");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_TRUE(json::parse(res->body)["parts"].empty()) << res->body;

  WorkerProcess worker(url_, dir_.File("worker.log"));
  res = a.Post("/v1/models?name=bracket&unit=mm&probability=quasi-static",
               testing::EncodeBinaryStl(testing::LBracket(50, 30, 5, 20)),
               "application/octet-stream");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json done = testing::WaitForJob(a, json::parse(res->body)["job"]["id"]);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  double x = 0;
  const double model_s = SecondsUntilMatched(b, png, 12.5, &x);
  std::printf("model ready on A: matched on B after %.3f s\n", model_s);
  EXPECT_LT(model_s, 1.0) << "x " << x << "\n" << node_b.Log();

  // Recalibrated on A: the origin 40 px to the right moves the part 10 mm to the left on B.
  const json moved = {{"mm_per_px", 0.25}, {"origin_px", {360.0, 240.0}}};
  res = a.Put("/v1/cameras/cell-1", moved.dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const double camera_s = SecondsUntilMatched(b, png, 2.5, &x);
  std::printf("camera changed on A: B's match moved after %.3f s\n", camera_s);
  EXPECT_LT(camera_s, 1.0) << "x " << x << "\n" << node_b.Log();
  EXPECT_EQ(worker.Stop(), 0);
}

}  // namespace
}  // namespace posedb
