#include "jobs/worker_pool.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/stopwatch.h"
#include "core/utf8.h"
#include "geometry/mesh_io.h"
#include "storage/sqlite_db.h"
#include "storage/sqlite_store.h"
#include "tests/support/test_paths.h"

namespace posedb::jobs {
namespace {

// A poses job's results with no poses. Every member is given: GCC 12 at -O3 takes the
// assignment of a short literal to a default-constructed member string for a read of
// uninitialised memory (-Wmaybe-uninitialized inside char_traits, a false positive).
storage::PosesJobResults EmptyPosesResults() { return {"{}", {}, {}, "{}", std::nullopt}; }

using storage::JobState;
using storage::JobType;

TEST(RetryableTest, TransientErrorsRetryAndBadInputDoesNot) {
  struct Case {
    core::Status status;
    int failures_before;
    bool retryable;
  };
  const Case cases[] = {
      {core::UnavailableError("busy", "database is locked"), 0, true},
      {core::DiskFullError("disk_full", "database or disk is full"), 0, true},
      {core::DiskFullError("disk_full", "database or disk is full"), 3, true},
      {core::InternalError("sqlite", "x"), 0, true},
      {core::DataLossError("corrupt", "x"), 0, true},
      {core::InvalidContentError("no_triangles", "x"), 0, false},
      {core::ResourceExhaustedError("too_many_triangles", "x"), 0, false},
      {core::ParserFailedError("parser_crashed", "x"), 0, true},
      {core::ParserFailedError("parser_crashed", "x"), 1, false},
      {core::ParserFailedError("parser_memory_limit", "x"), 1, false},
      {core::ParserFailedError("parser_timeout", "x"), 0, true},
      // The code decides, not the reason.
      {core::InvalidArgumentError("parser_crashed", "x"), 0, false},
      {core::ResourceExhaustedError("disk_full", "x"), 0, false},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(Retryable(c.status, c.failures_before), c.retryable)
        << c.status << " after " << c.failures_before << " failures";
  }
}

// A poses job whose first attempt could not write because the disk was full is queued again
// and succeeds once there is room, instead of failing its model for good.
// A model with its poses job queued.
storage::NewModel QueuedModel() {
  storage::NewModel in;
  in.model.id = storage::NewId("m");
  in.model.name = "bracket";
  in.model.format = "stl";
  in.model.unit = "mm";
  in.model.options_json = "{}";
  in.model.sha256 = "sha";
  in.original = "solid";
  in.job.id = storage::NewId("j");
  in.job.type = JobType::kPoses;
  in.job.model_id = in.model.id;
  in.job.max_attempts = 5;
  return in;
}

// The job as it is once it has left the queue (or after `seconds`).
storage::JobRecord WaitUntilFinal(storage::Store& store, const std::string& job_id,
                                  int seconds = 5) {
  storage::JobRecord job;
  for (int i = 0; i < 100 * seconds; ++i) {
    auto read = store.GetJob(job_id);
    if (read.ok()) job = *read;
    if (read.ok() && job.state != JobState::kQueued && job.state != JobState::kRunning) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return job;
}

TEST(WorkerPoolTest, AnAttemptThatFoundTheDiskFullIsRetried) {
  testing::TempDir dir;
  auto store = storage::OpenSqliteStore(dir.File("posedb.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  const storage::NewModel in = QueuedModel();
  ASSERT_TRUE((*store)->CreateModel(in).ok());

  // Every reading of the clock moves it on by 100 ms, so the 1 s back-off passes quickly.
  std::atomic<storage::TimestampMs> now{1'800'000'000'000};
  WorkerPoolOptions options;
  options.workers = 1;
  options.instance_id = "test";
  options.idle_poll = std::chrono::milliseconds(5);
  options.heartbeat = std::chrono::milliseconds(60'000);
  options.clock = [&now] { return now.fetch_add(100); };
  std::atomic<int> attempts{0};
  std::map<JobType, JobHandler> handlers;
  handlers[JobType::kPoses] = [&attempts](JobContext& context) {
    if (attempts.fetch_add(1) == 0) {
      return core::DiskFullError("disk_full", "database or disk is full");
    }
    return context.CompletePoses(EmptyPosesResults());
  };
  WorkerPool pool(**store, std::move(handlers), options);
  ASSERT_TRUE(pool.Start().ok());
  const storage::JobRecord job = WaitUntilFinal(**store, in.job.id);
  pool.Drain(std::chrono::milliseconds(0));
  EXPECT_EQ(job.state, JobState::kSucceeded) << job.error_json;
  EXPECT_EQ(job.failures, 1);
  EXPECT_EQ(attempts.load(), 2);
  auto model = (*store)->GetModel(in.model.id);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->status, storage::ModelStatus::kReady);
}

TEST(WorkerPoolTest, JobsAndTheThreadsTheyStartRunAtTheWorkersNiceness) {
  testing::TempDir dir;
  auto store = storage::OpenSqliteStore(dir.File("posedb.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  const storage::NewModel in = QueuedModel();
  ASSERT_TRUE((*store)->CreateModel(in).ok());
  WorkerPoolOptions options;
  options.workers = 1;
  options.instance_id = "test";
  options.idle_poll = std::chrono::milliseconds(5);
  options.nice = 7;
  std::atomic<int> job_nice{-100}, child_nice{-100};
  std::map<JobType, JobHandler> handlers;
  handlers[JobType::kPoses] = [&](JobContext& context) {
    job_nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
    std::thread([&] {
      child_nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
    }).join();
    return context.CompletePoses(EmptyPosesResults());
  };
  const int own_nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
  WorkerPool pool(**store, std::move(handlers), options);
  ASSERT_TRUE(pool.Start().ok());
  const storage::JobRecord job = WaitUntilFinal(**store, in.job.id);
  pool.Drain(std::chrono::milliseconds(0));
  EXPECT_EQ(job.state, JobState::kSucceeded) << job.error_json;
  EXPECT_EQ(job_nice.load(), std::min(19, own_nice + 7));
  EXPECT_EQ(child_nice.load(), std::min(19, own_nice + 7));
  // The thread that started the pool (the server's request threads) keeps its priority.
  EXPECT_EQ(::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid())), own_nice);
}

// Options for a pool of one worker that polls and renews often.
WorkerPoolOptions FastPoolOptions() {
  WorkerPoolOptions options;
  options.workers = 1;
  options.instance_id = "test";
  options.idle_poll = std::chrono::milliseconds(5);
  options.heartbeat = std::chrono::milliseconds(20);
  return options;
}

// Waits (at most 10 s) until `flag` is set.
bool WaitFor(const std::atomic<bool>& flag) {
  for (int i = 0; i < 1000 && !flag.load(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return flag.load();
}

// The heartbeat keeps the lease of a job that runs far longer than the lease and never reports
// progress, so the job is neither requeued nor fenced out.
TEST(WorkerPoolTest, TheHeartbeatKeepsTheLeaseOfALongJob) {
  testing::TempDir dir;
  auto store = storage::OpenSqliteStore(dir.File("posedb.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  const storage::NewModel in = QueuedModel();
  ASSERT_TRUE((*store)->CreateModel(in).ok());
  WorkerPoolOptions options = FastPoolOptions();
  options.lease_ms = 200;
  std::map<JobType, JobHandler> handlers;
  handlers[JobType::kPoses] = [](JobContext& context) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    return context.CompletePoses(EmptyPosesResults());
  };
  WorkerPool pool(**store, std::move(handlers), options);
  ASSERT_TRUE(pool.Start().ok());
  const storage::JobRecord job = WaitUntilFinal(**store, in.job.id);
  pool.Drain(std::chrono::milliseconds(0));
  EXPECT_EQ(job.state, JobState::kSucceeded) << job.error_json;
  EXPECT_EQ(job.attempts, 1);
}

// A cancel request reaches a running job that never reports progress through the heartbeat's
// renewal, and the job ends canceled.
TEST(WorkerPoolTest, TheHeartbeatPassesACancelRequestToTheRunningJob) {
  testing::TempDir dir;
  auto store = storage::OpenSqliteStore(dir.File("posedb.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  const storage::NewModel in = QueuedModel();
  ASSERT_TRUE((*store)->CreateModel(in).ok());
  std::atomic<bool> started{false};
  std::map<JobType, JobHandler> handlers;
  handlers[JobType::kPoses] = [&started](JobContext& context) {
    started = true;
    for (int i = 0; i < 1000 && !context.Canceled(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return context.Canceled() ? core::CancelledError("canceled", "the job was canceled")
                              : core::InternalError("test", "the cancel never arrived");
  };
  WorkerPool pool(**store, std::move(handlers), FastPoolOptions());
  ASSERT_TRUE(pool.Start().ok());
  ASSERT_TRUE(WaitFor(started));
  ASSERT_TRUE((*store)->CancelJob(in.job.id, WallClockMs()).ok());
  const storage::JobRecord job = WaitUntilFinal(**store, in.job.id);
  pool.Drain(std::chrono::milliseconds(0));
  EXPECT_EQ(job.state, JobState::kCanceled) << job.error_json;
}

// The heartbeat renews leases outside the pool's mutex: while its renewal waits for a database
// that another connection holds for writing, StopClaiming (the SIGTERM thread's call) returns
// at once instead of after the busy timeout.
TEST(WorkerPoolTest, ARenewalWaitingForTheDatabaseDoesNotBlockThePool) {
  testing::TempDir dir;
  const std::string path = dir.File("posedb.sqlite");
  storage::SqliteOptions sqlite;
  sqlite.busy_timeout_ms = 10'000;
  auto store = storage::OpenSqliteStore(path, sqlite);
  ASSERT_TRUE(store.ok()) << store.status();
  const storage::NewModel in = QueuedModel();
  ASSERT_TRUE((*store)->CreateModel(in).ok());
  std::atomic<bool> started{false}, finish{false};
  std::map<JobType, JobHandler> handlers;
  handlers[JobType::kPoses] = [&](JobContext& context) {
    started = true;
    WaitFor(finish);
    return context.CompletePoses(EmptyPosesResults());
  };
  WorkerPool pool(**store, std::move(handlers), FastPoolOptions());
  ASSERT_TRUE(pool.Start().ok());
  ASSERT_TRUE(WaitFor(started));

  auto writer = storage::sqlite::Connection::Open(path, 4000);
  ASSERT_TRUE(writer.ok()) << writer.status();
  ASSERT_TRUE((*writer)->Execute("BEGIN IMMEDIATE").ok());
  // Several heartbeats: the next renewal now waits for the write lock.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  core::Stopwatch watch;
  pool.StopClaiming();
  const double stop_ms = watch.ElapsedMs();
  ASSERT_TRUE((*writer)->Execute("ROLLBACK").ok());
  finish = true;
  const storage::JobRecord job = WaitUntilFinal(**store, in.job.id);
  pool.Drain(std::chrono::milliseconds(5000));
  // Generous for a loaded machine: holding the mutex across the renewal took the 10 s busy
  // timeout.
  EXPECT_LT(stop_ms, 5000);
  EXPECT_EQ(job.state, JobState::kSucceeded) << job.error_json;
}

// Issue 19: SIGTERM while a worker's claim waits for the database's write lock. The claim
// takes the job after StopClaiming (the SIGTERM thread's call) has returned; the job must not
// start, and goes back to the queue.
TEST(WorkerPoolTest, AClaimInFlightAtStopClaimingHandsItsJobBackUnstarted) {
  testing::TempDir dir;
  const std::string path = dir.File("posedb.sqlite");
  storage::SqliteOptions sqlite;
  sqlite.busy_timeout_ms = 10'000;
  auto store = storage::OpenSqliteStore(path, sqlite);
  ASSERT_TRUE(store.ok()) << store.status();
  const storage::NewModel in = QueuedModel();
  ASSERT_TRUE((*store)->CreateModel(in).ok());
  auto writer = storage::sqlite::Connection::Open(path, 4000);
  ASSERT_TRUE(writer.ok()) << writer.status();
  // Not claimable until the writer's transaction below commits.
  ASSERT_TRUE((*writer)->Execute("UPDATE jobs SET not_before_ms = 9000000000000000").ok());
  std::atomic<bool> ran{false};
  std::map<JobType, JobHandler> handlers;
  handlers[JobType::kPoses] = [&](JobContext& context) {
    ran = true;
    return context.CompletePoses(EmptyPosesResults());
  };
  WorkerPoolOptions options = FastPoolOptions();
  options.workers = 1;
  WorkerPool pool(**store, std::move(handlers), options);
  ASSERT_TRUE(pool.Start().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE((*writer)->Execute("BEGIN IMMEDIATE").ok());
  ASSERT_TRUE((*writer)->Execute("UPDATE jobs SET not_before_ms = 0").ok());
  // The worker's next poll now waits inside its claim for the write lock.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  pool.StopClaiming();
  ASSERT_TRUE((*writer)->Execute("COMMIT").ok());
  // The claim goes through now; give it time to (wrongly) start the job.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  pool.Drain(std::chrono::milliseconds(0));
  EXPECT_FALSE(ran.load());
  auto job = (*store)->GetJob(in.job.id);
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->state, JobState::kQueued);
  // It was claimed (the claim really was in flight) and handed back.
  EXPECT_EQ(job->attempts, 1);
}

// A glTF whose buffer refers to a file that cannot be opened, with a name assimp quotes in its
// error: quotes, a backslash and control characters (JSON escapes), then `padding` ASCII
// bytes and a long run of 2-, 3- and 4-byte UTF-8 characters, so that the cut of a long
// message falls inside a character for some padding.
std::string GltfWithAWildBufferName(int padding) {
  std::string name = R"(\"q\" back\\slash \u0001\t\u001f )" + std::string(padding, 'x');
  for (int i = 0; i < 40; ++i) name += "\xF0\x9F\x94\xA9\xC3\xA9\xE2\x82\xAC";
  return R"({"asset":{"version":"2.0"},"buffers":[{"uri":")" + name +
         R"(.bin","byteLength":36}],"bufferViews":[{"buffer":0,"byteLength":36}],)"
         R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",)"
         R"("max":[1,1,0],"min":[0,0,0]}],"meshes":[{"primitives":[{"attributes":)"
         R"({"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0})";
}

// The stored error, parsed: an object with a title and a detail that is valid UTF-8.
nlohmann::json ParsedError(const std::string& error_json) {
  EXPECT_TRUE(core::IsValidUtf8(error_json)) << error_json;
  const nlohmann::json error = nlohmann::json::parse(error_json, nullptr, false);
  EXPECT_TRUE(error.is_object()) << error_json;
  if (!error.is_object()) return nlohmann::json::object();
  EXPECT_TRUE(error.contains("title")) << error_json;
  EXPECT_TRUE(error.contains("detail") && error["detail"].is_string()) << error_json;
  return error;
}

// A job that fails with a message the mesh reader cut (REVIEW.md #5): the error stored for the
// job and its model parses, and its detail is valid UTF-8, cut between characters (no
// replacement character stands for half of one), whatever the alignment of the cut; a
// message with quotes, backslashes and control characters comes back exactly.
TEST(WorkerPoolTest, AFailedJobsErrorParsesWhateverCharactersItsMessageHas) {
  testing::TempDir dir;
  auto store = storage::OpenSqliteStore(dir.File("posedb.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  const std::string exact =
      "\"quoted\" back\\slash \x01\x1f\n\ttab Gr\xC3\xB6\xC3\x9F"
      "e \xE2\x82\xAC \xF0\x9F\x94\xA9 done";
  std::map<std::string, std::string> meshes;  // model id -> glTF; "" for `exact`
  std::vector<storage::NewModel> models;
  for (int padding = 0; padding <= 4; ++padding) {
    models.push_back(QueuedModel());
    models.back().original += std::to_string(padding);  // not the same upload
    meshes[models.back().model.id] = padding < 4 ? GltfWithAWildBufferName(padding) : "";
    ASSERT_TRUE((*store)->CreateModel(models.back()).ok());
  }
  std::map<JobType, JobHandler> handlers;
  handlers[JobType::kPoses] = [&](JobContext& context) -> core::Status {
    const std::string& gltf = meshes.at(context.job().model_id);
    if (gltf.empty()) return core::InvalidArgumentError("test", exact);
    geometry::LoadOptions options;
    options.format_hint = "gltf";
    return geometry::ReadMeshFromMemory(gltf, options).status();
  };
  WorkerPoolOptions options = FastPoolOptions();
  options.workers = 2;
  WorkerPool pool(**store, std::move(handlers), options);
  ASSERT_TRUE(pool.Start().ok());
  for (const storage::NewModel& in : models) {
    const storage::JobRecord job = WaitUntilFinal(**store, in.job.id, 60);
    ASSERT_EQ(job.state, JobState::kFailed) << job.error_json;
    auto model = (*store)->GetModel(in.model.id);
    ASSERT_TRUE(model.ok()) << model.status();
    EXPECT_EQ(model->status, storage::ModelStatus::kFailed);
    for (const std::string& error_json : {job.error_json, model->error_json}) {
      const nlohmann::json error = ParsedError(error_json);
      const std::string detail = error.value("detail", "");
      EXPECT_EQ(detail.find("\xEF\xBF\xBD"), std::string::npos) << "a split character: " << detail;
      if (meshes.at(in.model.id).empty()) {
        EXPECT_EQ(detail, exact);
        EXPECT_EQ(error.value("reason", ""), "test");
      } else {
        EXPECT_EQ(error.value("reason", ""), "unreadable") << detail;
        EXPECT_NE(detail.find("\"q\" back\\slash"), std::string::npos) << detail;
        EXPECT_EQ(detail.substr(detail.size() - 3), "...") << "cut: " << detail;
      }
    }
  }
  pool.Drain(std::chrono::milliseconds(0));
}

}  // namespace
}  // namespace posedb::jobs
