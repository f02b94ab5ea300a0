// Several posedb processes on one PostgreSQL database (issue 17): two API nodes that run no
// jobs (serve --workers 0) and a `posedb worker` that runs them, all real processes on the
// cluster scripts/test starts (POSEDB_TEST_POSTGRES_URL), in a schema of this test's own.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"
#include "storage/pg_store.h"
#include "tests/support/job_wait.h"
#include "tests/support/server_process.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/test_paths.h"

namespace posedb {
namespace {

using json = nlohmann::json;

// `posedb worker --db url extra...`, its output in `log`; stopped by Stop().
class WorkerProcess {
 public:
  WorkerProcess(const std::string& url, const std::string& log, const char* lease_s = "15") {
    pid_ = fork();
    if (pid_ == 0) {
      const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(fd, 1);
      dup2(fd, 2);
      const std::string binary = testing::PosedbBinary();
      execl(binary.c_str(), binary.c_str(), "worker", "--db", url.c_str(), "--workers", "1",
            "--drop-threads", "1", "--lease-s", lease_s, static_cast<char*>(nullptr));
      _exit(127);
    }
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

 private:
  pid_t pid_ = -1;
};

class ScaleOutTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* url = std::getenv("POSEDB_TEST_POSTGRES_URL");
    if (url == nullptr) {
      if (std::getenv("POSEDB_REQUIRE_POSTGRES") != nullptr) {
        FAIL() << "POSEDB_REQUIRE_POSTGRES is set but POSEDB_TEST_POSTGRES_URL is not";
      }
      GTEST_SKIP() << "POSEDB_TEST_POSTGRES_URL is not set (scripts/test starts a cluster)";
    }
    base_url_ = url;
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
  const std::string slow =
      testing::ReadFileBytes(testing::CorpusMesh("odedstein-meshes/hammer.obj"));
  auto res = client.Post("/v1/models?name=hammer&format=obj", slow, "application/octet-stream");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json created = json::parse(res->body);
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
  res = client.Get("/v1/models/" + model_id);
  ASSERT_TRUE(res);
  const json model = json::parse(res->body);
  EXPECT_EQ(model["status"], "ready");
  res = client.Get("/v1/models/" + model_id + "/poses");
  ASSERT_TRUE(res);
  EXPECT_EQ(json::parse(res->body)["poses"].size(), model["pose_count"].get<std::size_t>());
  EXPECT_GT(model["pose_count"].get<int>(), 0);
  EXPECT_EQ(second.Stop(), 0);
}

}  // namespace
}  // namespace posedb
