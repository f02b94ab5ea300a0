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

#include "core/stopwatch.h"
#include "storage/sqlite_db.h"
#include "storage/sqlite_store.h"
#include "tests/support/test_paths.h"

namespace posedb::jobs {
namespace {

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
      {core::ResourceExhaustedError("disk_full", "database or disk is full"), 0, true},
      {core::ResourceExhaustedError("disk_full", "database or disk is full"), 3, true},
      {core::InternalError("sqlite", "x"), 0, true},
      {core::DataLossError("corrupt", "x"), 0, true},
      {core::InvalidArgumentError("no_triangles", "x"), 0, false},
      {core::ResourceExhaustedError("too_many_triangles", "x"), 0, false},
      {core::InvalidArgumentError("parser_crashed", "x"), 0, true},
      {core::InvalidArgumentError("parser_crashed", "x"), 1, false},
      {core::ResourceExhaustedError("parser_memory_limit", "x"), 1, false},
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

// The job as it is once it has left the queue (or after 5 s).
storage::JobRecord WaitUntilFinal(storage::Store& store, const std::string& job_id) {
  storage::JobRecord job;
  for (int i = 0; i < 500; ++i) {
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
      return core::ResourceExhaustedError("disk_full", "database or disk is full");
    }
    storage::PosesJobResults results;
    results.summary_json = "{}";
    results.job_result_json = "{}";
    return context.CompletePoses(results);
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
    storage::PosesJobResults results;
    results.summary_json = "{}";
    results.job_result_json = "{}";
    return context.CompletePoses(results);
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
    storage::PosesJobResults results;
    results.summary_json = "{}";
    results.job_result_json = "{}";
    return context.CompletePoses(results);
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
    storage::PosesJobResults results;
    results.summary_json = "{}";
    results.job_result_json = "{}";
    return context.CompletePoses(results);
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

}  // namespace
}  // namespace posedb::jobs
