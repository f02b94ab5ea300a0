#include "storage/store.h"

#include <atomic>
#include <cstdlib>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "core/sha256.h"
#include "storage/pg_store.h"
#include "storage/sqlite_store.h"
#include "tests/support/pg_sql.h"
#include "tests/support/test_paths.h"
#include "tests/support/test_postgres.h"

// The store and queue suite, run against every backend: SQLite (a file in a temporary
// directory) and PostgreSQL (a schema of its own in the cluster POSEDB_TEST_POSTGRES_URL
// names; scripts/test starts one). Without that variable the PostgreSQL instances skip, unless
// POSEDB_REQUIRE_POSTGRES is set (scripts/test and so CI set it): then they fail.
namespace posedb::storage {
namespace {

constexpr TimestampMs kNow = 1'800'000'000'000;
constexpr TimestampMs kLease = 10'000;

// Names appended, not "p" + std::to_string(i): GCC 12 at -O3 warns (-Wrestrict, a false
// positive) about that operator+ inlined here, and warnings are errors.
std::string Named(const char* prefix, int i) {
  return std::string(prefix).append(std::to_string(i));
}

class StoreTest : public ::testing::TestWithParam<std::string> {
 protected:
  bool postgres() const { return GetParam() == "postgresql"; }

  void SetUp() override {
    if (postgres()) {
      POSEDB_SKIP_WITHOUT_TEST_POSTGRES();
      url_ = testing::TestPostgresUrl();
      // A schema of its own: tests are independent and may run in parallel.
      schema_ = NewId("t");
    } else {
      path_ = dir_.File("posedb.sqlite");
    }
    auto store = Open();
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = std::move(*store);
  }

  void TearDown() override {
    store_.reset();
    if (!schema_.empty()) {
      const core::Status dropped = DropPostgresSchema(url_, schema_);
      EXPECT_TRUE(dropped.ok()) << dropped;
    }
  }

  // Another store on the same database, as another process would open it.
  core::Result<std::unique_ptr<Store>> Open() {
    if (postgres()) {
      PgOptions options;
      options.schema = schema_;
      return OpenPostgresStore(url_, options);
    }
    return OpenSqliteStore(path_);
  }

  NewModel Upload(const std::string& bytes, const std::string& options = R"({"a":1})") {
    NewModel in;
    in.model.id = NewId("m");
    in.model.name = "bracket";
    in.model.format = "stl";
    in.model.unit = "mm";
    in.model.options_json = options;
    in.model.sha256 = "sha-of-" + bytes;
    in.model.size_bytes = static_cast<std::int64_t>(bytes.size());
    in.model.created_ms = kNow;
    in.original = bytes;
    in.job.id = NewId("j");
    in.job.type = JobType::kPoses;
    in.job.model_id = in.model.id;
    in.job.created_ms = kNow;
    in.job.max_attempts = 2;
    return in;
  }

  Lease Claim(const std::string& owner, TimestampMs now = kNow) {
    auto lease = store_->ClaimJob(owner, now, kLease);
    EXPECT_TRUE(lease.ok()) << lease.status();
    EXPECT_TRUE(lease->has_value());
    return lease->value();
  }

  PosesJobResults Results(const std::string& model_id, int poses) {
    PosesJobResults results;
    results.summary_json = R"({"mesh":{}})";
    for (int i = 0; i < poses; ++i) {
      PoseRecord pose;
      pose.model_id = model_id;
      pose.index = i;
      pose.probability = 1.0 / poses;
      pose.transform[0] = pose.transform[5] = pose.transform[10] = pose.transform[15] = 1;
      pose.transform[3] = 0.5 * i;
      pose.json = "{\"index\":" + std::to_string(i) + "}";
      results.poses.push_back(pose);
      RenderRecord render;
      render.model_id = model_id;
      render.pose_index = i;
      render.kind = "mask";
      render.png = std::string("\x89PNG\0\1", 6) + std::to_string(i);
      render.sha256 = "h" + std::to_string(i);
      render.width = 64;
      render.height = 48;
      render.px_per_mm = 4;
      render.origin_u = 32;
      render.origin_v = 24;
      results.renders.push_back(render);
    }
    results.job_result_json = R"({"poses":2})";
    return results;
  }

  // Rows of the blob table, read behind the store's back.
  int BlobRows() {
    if (postgres()) return std::stoi(testing::PgSql(url_, schema_, "SELECT COUNT(*) FROM blobs"));
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    sqlite3_stmt* stmt = nullptr;
    sqlite3_prepare_v2(db, "SELECT COUNT(*) FROM blobs", -1, &stmt, nullptr);
    EXPECT_EQ(sqlite3_step(stmt), SQLITE_ROW);
    const int rows = sqlite3_column_int(stmt, 0);
    sqlite3_finalize(stmt);
    sqlite3_close(db);
    return rows;
  }

  testing::TempDir dir_;
  std::string path_;
  std::string url_;
  std::string schema_;
  std::unique_ptr<Store> store_;
};

TEST_P(StoreTest, FreshDatabaseIsMigratedAndReopens) {
  ASSERT_TRUE(store_->CreateModel(Upload("kept")).ok());
  store_.reset();
  auto again = Open();
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(*(*again)->CountModels(), 1);
}

TEST_P(StoreTest, UploadKeepsTheOriginalBytesAndQueuesAJob) {
  const std::string bytes("solid x\0\xff binary", 17);
  auto created = store_->CreateModel(Upload(bytes));
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_TRUE(created->created);
  EXPECT_EQ(created->model.status, ModelStatus::kQueued);
  EXPECT_EQ(created->job.state, JobState::kQueued);
  EXPECT_EQ(created->job.model_id, created->model.id);
  auto original = store_->GetOriginal(created->model.id);
  ASSERT_TRUE(original.ok());
  EXPECT_EQ(*original, bytes);
  EXPECT_EQ(store_->GetModel("m_nope").status().code(), core::StatusCode::kNotFound);
}

TEST_P(StoreTest, SameBytesAndOptionsReturnTheExistingModel) {
  auto first = store_->CreateModel(Upload("abc"));
  auto again = store_->CreateModel(Upload("abc"));
  auto other_options = store_->CreateModel(Upload("abc", R"({"a":2})"));
  ASSERT_TRUE(again.ok() && other_options.ok());
  EXPECT_FALSE(again->created);
  EXPECT_EQ(again->model.id, first->model.id);
  EXPECT_EQ(again->job.id, first->job.id);
  EXPECT_TRUE(other_options->created);
  EXPECT_EQ(*store_->CountModels(), 2);
}

TEST_P(StoreTest, ListPagesNewestFirst) {
  for (int i = 0; i < 5; ++i) {
    NewModel in = Upload("m" + std::to_string(i));
    in.model.created_ms = kNow + i;
    ASSERT_TRUE(store_->CreateModel(in).ok());
  }
  auto page = store_->ListModels(Page{2, 1});
  ASSERT_TRUE(page.ok());
  ASSERT_EQ(page->size(), 2u);
  EXPECT_EQ((*page)[0].created_ms, kNow + 3);
  EXPECT_EQ((*page)[1].created_ms, kNow + 2);
}

TEST_P(StoreTest, CompletedJobWritesPosesRendersAndModelInOneGo) {
  auto created = store_->CreateModel(Upload("part"));
  const Lease lease = Claim("worker-1");
  EXPECT_EQ(lease.attempt, 1);
  EXPECT_EQ(store_->GetModel(created->model.id)->status, ModelStatus::kComputing);
  ASSERT_TRUE(store_->CompletePosesJob(lease, Results(created->model.id, 3), kNow + 5).ok());
  auto model = store_->GetModel(created->model.id);
  EXPECT_EQ(model->status, ModelStatus::kReady);
  EXPECT_EQ(model->pose_count, 3);
  auto poses = store_->ListPoses(created->model.id);
  ASSERT_EQ(poses->size(), 3u);
  EXPECT_DOUBLE_EQ((*poses)[2].transform[3], 1.0);
  EXPECT_EQ((*poses)[1].json, "{\"index\":1}");
  auto render = store_->GetRender(created->model.id, 2, "mask");
  ASSERT_TRUE(render.ok());
  EXPECT_EQ(render->png, std::string("\x89PNG\0\1", 6) + "2");
  EXPECT_EQ(render->width, 64);
  auto job = store_->GetJob(lease.job.id);
  EXPECT_EQ(job->state, JobState::kSucceeded);
  EXPECT_DOUBLE_EQ(job->progress, 1.0);
  EXPECT_EQ(job->result_json, R"({"poses":2})");
}

TEST_P(StoreTest, APosesJobReplacesTheMatchIndexWithItsOwnOrNone) {
  MatchIndexRecord old;
  old.format_version = 1;
  old.source_sha256 = "old-renders";
  old.features = std::string("old\0index", 9);
  old.created_ms = kNow;
  // With an index: the job's replaces the one stored before, in the same transaction.
  auto with = store_->CreateModel(Upload("with"));
  old.model_id = with->model.id;
  ASSERT_TRUE(store_->PutMatchIndex(old).ok());
  PosesJobResults results = Results(with->model.id, 2);
  MatchIndexRecord built;
  built.format_version = 2;
  built.source_sha256 = MatchIndexSourceSha256(results.renders);
  built.features = std::string("new\0index\xff", 10);
  built.created_ms = kNow + 4;
  results.match_index = built;
  ASSERT_TRUE(store_->CompletePosesJob(Claim("worker-1"), results, kNow + 5).ok());
  auto stored = store_->GetMatchIndex(with->model.id);
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_EQ(stored->format_version, 2);
  EXPECT_EQ(stored->source_sha256, built.source_sha256);
  EXPECT_EQ(stored->features, built.features);
  EXPECT_EQ(stored->created_ms, kNow + 4);
  // Without one: the stale index goes, so no reader takes it for the new renders.
  auto without = store_->CreateModel(Upload("without"));
  old.model_id = without->model.id;
  ASSERT_TRUE(store_->PutMatchIndex(old).ok());
  ASSERT_TRUE(
      store_->CompletePosesJob(Claim("worker-1"), Results(without->model.id, 1), kNow + 6).ok());
  EXPECT_EQ(store_->GetMatchIndex(without->model.id).status().code(), core::StatusCode::kNotFound);
}

// Blobs are addressed by their own hash, whatever the record said, and read back by it.
TEST_P(StoreTest, UploadsPicturesAndIndexesAreBlobsUnderTheirOwnSha256) {
  const std::string bytes("solid\0part", 10);
  auto created = store_->CreateModel(Upload(bytes));
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_EQ(created->model.sha256, core::Sha256Hex(bytes));
  EXPECT_EQ(*store_->GetBlob(created->model.sha256), bytes);
  PosesJobResults results = Results(created->model.id, 2);
  MatchIndexRecord index;
  index.format_version = 2;
  index.features = std::string("index\0\xff", 7);
  results.match_index = index;
  ASSERT_TRUE(store_->CompletePosesJob(Claim("w"), results, kNow + 1).ok());
  auto render = store_->GetRender(created->model.id, 1, "mask");
  ASSERT_TRUE(render.ok()) << render.status();
  EXPECT_EQ(render->sha256, core::Sha256Hex(results.renders[1].png));
  EXPECT_EQ(*store_->GetBlob(render->sha256), results.renders[1].png);
  EXPECT_EQ((*store_->ListRenders(created->model.id))[1].sha256, render->sha256);
  EXPECT_EQ(*store_->GetBlob(core::Sha256Hex(index.features)), index.features);
  EXPECT_EQ(store_->GetMatchIndex(created->model.id)->features, index.features);
  EXPECT_EQ(BlobRows(), 4);  // the upload, two PNGs, the index
  EXPECT_EQ(store_->GetBlob(core::Sha256Hex("nothing")).status().reason(), "blob_not_found");
}

// Two models of the same bytes (other options) with the same pictures share every blob; a
// blob goes with the last row that refers to it.
TEST_P(StoreTest, IdenticalContentIsStoredOnceAndGoesWithItsLastReference) {
  auto first = store_->CreateModel(Upload("shared"));
  auto second = store_->CreateModel(Upload("shared", R"({"a":2})"));
  ASSERT_TRUE(first.ok() && second.ok());
  ASSERT_TRUE(second->created);
  for (int job = 0; job < 2; ++job) {
    const Lease lease = Claim("w");
    ASSERT_TRUE(store_->CompletePosesJob(lease, Results(lease.job.model_id, 3), kNow + 1).ok());
  }
  EXPECT_EQ(BlobRows(), 1 + 3);
  // A rerun with other pictures releases the old ones no other model shows.
  PosesJobResults redrawn = Results(second->model.id, 3);
  redrawn.renders[0].png += "-redrawn";
  ASSERT_TRUE(store_
                  ->EnqueueJob([&] {
                    JobRecord job;
                    job.id = NewId("j");
                    job.model_id = second->model.id;
                    job.created_ms = kNow + 2;
                    return job;
                  }())
                  .ok());
  ASSERT_TRUE(store_->CompletePosesJob(Claim("w", kNow + 3), redrawn, kNow + 4).ok());
  EXPECT_EQ(BlobRows(), 1 + 3 + 1);
  ASSERT_TRUE(store_->DeleteModel(first->model.id).ok());
  EXPECT_EQ(BlobRows(), 1 + 3);  // the first model's pose-0 picture was its alone
  EXPECT_EQ(*store_->GetOriginal(second->model.id), "shared");
  ASSERT_TRUE(store_->DeleteModel(second->model.id).ok());
  EXPECT_EQ(BlobRows(), 0);
}

TEST_P(StoreTest, AMatchIndexSourceIsTheHashOfThePoseRendersInTheirOrder) {
  auto render = [](int pose_index, const char* kind, const char* sha256) {
    RenderRecord r;
    r.pose_index = pose_index;
    r.kind = kind;
    r.sha256 = sha256;
    return r;
  };
  const std::vector<RenderRecord> listed = {
      render(-1, "contact-sheet", "c"), render(-1, "overview", "o"), render(0, "height", "h0"),
      render(0, "mask", "m0"),          render(0, "shaded", "s0"),   render(1, "mask", "m1")};
  // The hash the server has always computed over the rows of ListRenders.
  EXPECT_EQ(MatchIndexSourceSha256(listed), core::Sha256Hex("0heighth00maskm00shadeds01maskm1"));
  // Any order and other kinds give the same.
  std::vector<RenderRecord> shuffled = {listed[5], listed[4], listed[0],
                                        listed[3], listed[2], render(1, "landing", "l")};
  EXPECT_EQ(MatchIndexSourceSha256(shuffled), MatchIndexSourceSha256(listed));
  shuffled[0].sha256 = "m1-redrawn";
  EXPECT_NE(MatchIndexSourceSha256(shuffled), MatchIndexSourceSha256(listed));
}

TEST_P(StoreTest, AStaleWorkerCannotOverwriteARerun) {
  auto created = store_->CreateModel(Upload("part"));
  const Lease stale = Claim("worker-1");
  // The lease runs out; the job is requeued and claimed again by another worker.
  EXPECT_EQ(*store_->RequeueExpired(kNow + kLease + 1), 1);
  const Lease fresh = Claim("worker-2", kNow + kLease + 2);
  EXPECT_EQ(fresh.attempt, 2);
  EXPECT_EQ(*store_->RenewLease(stale, 0.5, kNow + kLease + 3, kLease), LeaseStatus::kLost);
  const core::Status late = store_->CompletePosesJob(stale, Results(created->model.id, 5), kNow);
  EXPECT_EQ(late.reason(), "lease_lost");
  EXPECT_TRUE(store_->ListPoses(created->model.id)->empty());
  ASSERT_TRUE(store_->CompletePosesJob(fresh, Results(created->model.id, 2), kNow).ok());
  EXPECT_EQ(store_->ListPoses(created->model.id)->size(), 2u);
}

TEST_P(StoreTest, ConcurrentWorkersClaimEveryJobExactlyOnce) {
  // Names appended, not "p" + std::to_string(i): GCC 12 at -O3 warns (-Wrestrict, a false
  // positive) about that operator+ inlined here, and warnings are errors.
  const auto named = [](const char* prefix, int i) {
    return std::string(prefix).append(std::to_string(i));
  };
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(store_->CreateModel(Upload(named("p", i))).ok());
  std::mutex mu;
  std::multiset<std::string> claimed;
  std::vector<std::thread> workers;
  for (int w = 0; w < 4; ++w) {
    workers.emplace_back([&, w] {
      for (;;) {
        auto lease = store_->ClaimJob(named("w", w), kNow, kLease);
        ASSERT_TRUE(lease.ok()) << lease.status();
        if (!lease->has_value()) return;
        std::lock_guard<std::mutex> lock(mu);
        claimed.insert(lease->value().job.id);
      }
    });
  }
  for (auto& t : workers) t.join();
  EXPECT_EQ(claimed.size(), 40u);
  EXPECT_EQ(std::set<std::string>(claimed.begin(), claimed.end()).size(), 40u);
}

TEST_P(StoreTest, FailuresRetryWithBackOffThenFailTheModel) {
  auto created = store_->CreateModel(Upload("part"));  // max_attempts 2
  Lease first = Claim("w");
  ASSERT_TRUE(store_->FailJob(first, R"({"title":"x"})", true, kNow + 1000, kNow).ok());
  EXPECT_EQ(store_->GetJob(first.job.id)->state, JobState::kQueued);
  EXPECT_FALSE(store_->ClaimJob("w", kNow + 999, kLease)->has_value());  // backing off
  Lease second = Claim("w", kNow + 1000);
  EXPECT_EQ(second.attempt, 2);
  ASSERT_TRUE(store_->FailJob(second, R"({"title":"y"})", true, kNow + 2000, kNow).ok());
  EXPECT_EQ(store_->GetJob(first.job.id)->state, JobState::kFailed);
  auto model = store_->GetModel(created->model.id);
  EXPECT_EQ(model->status, ModelStatus::kFailed);
  EXPECT_EQ(model->error_json, R"({"title":"y"})");
}

TEST_P(StoreTest, LostLeasesDoNotUseUpAttemptsButAPoisonJobEnds) {
  auto created = store_->CreateModel(Upload("part"));  // max_attempts 2
  TimestampMs now = kNow;
  const int claims_allowed = 2 + kMaxLostLeases;
  for (int claim = 1; claim <= claims_allowed; ++claim) {
    EXPECT_EQ(Claim("crashing-server", now).attempt, claim);
    now += kLease + 1;
    EXPECT_EQ(*store_->RequeueExpired(now), 1);
    const JobState expected = claim < claims_allowed ? JobState::kQueued : JobState::kFailed;
    EXPECT_EQ(store_->GetJob(created->job.id)->state, expected) << "claim " << claim;
  }
  const auto job = store_->GetJob(created->job.id);
  EXPECT_EQ(job->failures, 0);
  EXPECT_EQ(store_->GetModel(created->model.id)->status, ModelStatus::kFailed);
}

TEST_P(StoreTest, CancelStopsQueuedJobsAtOnceAndAsksRunningOnes) {
  auto a = store_->CreateModel(Upload("a"));
  auto b = store_->CreateModel(Upload("b"));
  const Lease running = Claim("w");
  const std::string queued_id = running.job.id == a->job.id ? b->job.id : a->job.id;
  EXPECT_EQ(store_->CancelJob(queued_id, kNow)->state, JobState::kCanceled);
  EXPECT_EQ(store_->CancelJob(running.job.id, kNow)->cancel_requested, true);
  EXPECT_EQ(*store_->RenewLease(running, 0.3, kNow, kLease), LeaseStatus::kCancelRequested);
  ASSERT_TRUE(store_->AcknowledgeCancel(running, kNow).ok());
  EXPECT_EQ(store_->GetJob(running.job.id)->state, JobState::kCanceled);
  EXPECT_EQ(store_->CancelJob(running.job.id, kNow).status().reason(), "job_finished");
}

TEST_P(StoreTest, DeletingAModelRemovesItsDataAndCancelsItsJob) {
  auto created = store_->CreateModel(Upload("part"));
  const Lease lease = Claim("w");
  ASSERT_TRUE(store_->DeleteModel(created->model.id).ok());
  EXPECT_EQ(store_->GetModel(created->model.id).status().code(), core::StatusCode::kNotFound);
  EXPECT_EQ(store_->GetRender(created->model.id, 0, "mask").status().code(),
            core::StatusCode::kNotFound);
  EXPECT_EQ(store_->GetJob(lease.job.id)->state, JobState::kCanceled);
  EXPECT_EQ(store_->CompletePosesJob(lease, Results(created->model.id, 1), kNow).reason(),
            "lease_lost");
  EXPECT_EQ(store_->DeleteModel(created->model.id).code(), core::StatusCode::kNotFound);
}

TEST_P(StoreTest, ReleasedLeasesGoBackToTheQueue) {
  ASSERT_TRUE(store_->CreateModel(Upload("part")).ok());
  const Lease lease = Claim("draining-worker");
  EXPECT_EQ(*store_->ReleaseLeases("draining-worker", kNow), 1);
  EXPECT_EQ(store_->GetJob(lease.job.id)->state, JobState::kQueued);
  EXPECT_EQ(Claim("next").attempt, 2);
}

TEST_P(StoreTest, DropRunsAndCamerasRoundTrip) {
  auto created = store_->CreateModel(Upload("part"));
  ASSERT_TRUE(store_->CompletePosesJob(Claim("w"), Results(created->model.id, 2), kNow).ok());
  JobRecord drop_job;
  drop_job.id = NewId("j");
  drop_job.type = JobType::kDrops;
  drop_job.model_id = created->model.id;
  drop_job.created_ms = kNow + 1;
  ASSERT_TRUE(store_->EnqueueJob(drop_job).ok());
  const Lease lease = Claim("w", kNow + 2);
  EXPECT_EQ(lease.job.type, JobType::kDrops);
  DropJobResults results;
  results.run.id = NewId("d");
  results.run.model_id = created->model.id;
  results.run.drops = 100;
  results.run.type_ii = 1;
  results.run.result_json = R"({"drops":100})";
  results.run.counts = {{0, 60, 0.6, 0.5, 0.7, 0.55}, {1, 39, 0.39, 0.3, 0.49, 0.45}};
  ASSERT_TRUE(store_->CompleteDropJob(lease, results, kNow + 3).ok());
  auto run = store_->GetDropRun(results.run.id);
  ASSERT_TRUE(run.ok());
  EXPECT_EQ(run->counts.size(), 2u);
  EXPECT_EQ(run->counts[1].count, 39);
  EXPECT_EQ(run->type_ii, 1);
  EXPECT_EQ(store_->ListDropRuns(created->model.id)->size(), 1u);

  CameraRecord camera{NewId("c"), "cell-3", R"({"mm_per_px":0.2})", kNow, kNow};
  ASSERT_TRUE(store_->CreateCamera(camera).ok());
  camera.name = "cell-4";
  camera.updated_ms = kNow + 9;
  EXPECT_EQ(store_->UpdateCamera(camera)->name, "cell-4");
  EXPECT_EQ(store_->ListCameras()->size(), 1u);
  ASSERT_TRUE(store_->DeleteCamera(camera.id).ok());
  EXPECT_EQ(store_->GetCamera(camera.id).status().code(), core::StatusCode::kNotFound);
}

// Many claimers on their own connections (as many worker processes would be) take every one of
// 1,200 jobs exactly once.
TEST_P(StoreTest, ManyClaimersOnTheirOwnConnectionsTakeEachOfManyJobsOnce) {
  auto created = store_->CreateModel(Upload("part"));
  ASSERT_TRUE(created.ok()) << created.status();
  ASSERT_TRUE(store_->CompletePosesJob(Claim("w"), Results(created->model.id, 1), kNow).ok());
  constexpr int kJobs = 1200;
  for (int i = 0; i < kJobs; ++i) {
    JobRecord job;
    job.id = NewId("j");
    job.type = JobType::kDrops;
    job.model_id = created->model.id;
    job.created_ms = kNow + i;
    ASSERT_TRUE(store_->EnqueueJob(job).ok());
  }
  constexpr int kClaimers = 6;
  std::vector<std::unique_ptr<Store>> stores;
  for (int w = 0; w < kClaimers; ++w) {
    auto store = Open();
    ASSERT_TRUE(store.ok()) << store.status();
    stores.push_back(std::move(*store));
  }
  std::mutex mu;
  std::multiset<std::string> claimed;
  std::vector<int> per_claimer(kClaimers, 0);
  std::vector<std::thread> workers;
  for (int w = 0; w < kClaimers; ++w) {
    workers.emplace_back([&, w] {
      for (;;) {
        auto lease = stores[w]->ClaimJob(Named("w", w), kNow + kJobs, kLease);
        if (!lease.ok() && lease.status().reason() == "busy") continue;
        ASSERT_TRUE(lease.ok()) << lease.status();
        if (!lease->has_value()) return;
        ++per_claimer[w];
        std::lock_guard<std::mutex> lock(mu);
        claimed.insert(lease->value().job.id);
      }
    });
  }
  for (auto& t : workers) t.join();
  EXPECT_EQ(claimed.size(), static_cast<std::size_t>(kJobs));
  EXPECT_EQ(std::set<std::string>(claimed.begin(), claimed.end()).size(),
            static_cast<std::size_t>(kJobs));
  const auto counts = store_->CountJobs();
  ASSERT_TRUE(counts.ok());
  EXPECT_EQ(counts->running, kJobs);
  EXPECT_EQ(counts->queued, 0);
  EXPECT_EQ(counts->succeeded, 1);  // the model's poses job
}

// Workers complete their jobs while a rescuer requeues every running job it can, as if every
// lease had run out: each completion either lands (the fence held) or is refused as
// lease_lost, never both for one attempt; every job ends in exactly one terminal state, and a
// succeeded job has exactly the one drop run its successful completion wrote.
TEST_P(StoreTest, CompletionsRacingARescuerLandOnlyWhileTheirLeaseIsHeld) {
  auto created = store_->CreateModel(Upload("part"));
  ASSERT_TRUE(created.ok()) << created.status();
  ASSERT_TRUE(store_->CompletePosesJob(Claim("w"), Results(created->model.id, 1), kNow).ok());
  constexpr int kJobs = 150;
  for (int i = 0; i < kJobs; ++i) {
    JobRecord job;
    job.id = NewId("j");
    job.type = JobType::kDrops;
    job.model_id = created->model.id;
    job.created_ms = kNow + i;
    job.max_attempts = 3;
    ASSERT_TRUE(store_->EnqueueJob(job).ok());
  }
  constexpr int kWorkers = 4;
  std::vector<std::unique_ptr<Store>> stores;
  for (int w = 0; w <= kWorkers; ++w) {
    auto store = Open();
    ASSERT_TRUE(store.ok()) << store.status();
    stores.push_back(std::move(*store));
  }
  std::atomic<bool> rescuing{true};
  std::mutex mu;
  std::set<std::pair<std::string, int>> attempts;  // (job, attempt) claimed
  std::map<std::string, int> completed;            // successful completions per job
  int duplicate_attempts = 0;
  std::vector<std::thread> threads;
  for (int w = 0; w < kWorkers; ++w) {
    threads.emplace_back([&, w] {
      Store& store = *stores[w];
      for (;;) {
        auto lease = store.ClaimJob(Named("w", w), kNow, kLease);
        if (!lease.ok() && lease.status().reason() == "busy") continue;
        ASSERT_TRUE(lease.ok()) << lease.status();
        if (!lease->has_value()) {
          if (!rescuing) return;
          std::this_thread::yield();
          continue;
        }
        const Lease& held = lease->value();
        {
          std::lock_guard<std::mutex> lock(mu);
          if (!attempts.insert({held.job.id, held.attempt}).second) ++duplicate_attempts;
        }
        DropJobResults results;
        results.run.id = NewId("d");
        results.run.model_id = held.job.model_id;
        results.run.drops = held.attempt;
        results.job_result_json = "{}";
        core::Status done = store.CompleteDropJob(held, results, kNow + 1);
        while (done.reason() == "busy") done = store.CompleteDropJob(held, results, kNow + 1);
        if (done.ok()) {
          std::lock_guard<std::mutex> lock(mu);
          ++completed[held.job.id];
        } else {
          ASSERT_EQ(done.reason(), "lease_lost") << done;
        }
      }
    });
  }
  threads.emplace_back([&] {
    Store& rescuer = *stores[kWorkers];
    for (int round = 0; round < 300; ++round) {
      auto requeued = rescuer.RequeueExpired(kNow + 2 * kLease);
      if (!requeued.ok()) {
        EXPECT_EQ(requeued.status().reason(), "busy") << requeued.status();
      }
    }
    rescuing = false;
  });
  for (auto& t : threads) t.join();
  EXPECT_EQ(duplicate_attempts, 0);
  const auto counts = store_->CountJobs();
  ASSERT_TRUE(counts.ok());
  EXPECT_EQ(counts->queued + counts->running, 0);
  EXPECT_EQ(counts->succeeded + counts->failed, kJobs + 1);  // and the model's poses job
  const auto runs = store_->ListDropRuns(created->model.id);
  ASSERT_TRUE(runs.ok());
  std::map<std::string, int> runs_of_job;
  for (const DropRunRecord& run : *runs) ++runs_of_job[run.job_id];
  int succeeded = 0;
  for (const auto& [job_id, n] : completed) {
    EXPECT_EQ(n, 1) << job_id << " completed more than once";
    EXPECT_EQ(runs_of_job[job_id], 1) << job_id;
    const auto job = store_->GetJob(job_id);
    ASSERT_TRUE(job.ok());
    EXPECT_EQ(job->state, JobState::kSucceeded) << job_id;
    ++succeeded;
  }
  EXPECT_EQ(runs->size(), completed.size());
  EXPECT_EQ(succeeded + 1, counts->succeeded);  // and the model's poses job
  EXPECT_GT(succeeded, 0);
}

INSTANTIATE_TEST_SUITE_P(Backends, StoreTest, ::testing::Values("sqlite", "postgresql"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

}  // namespace
}  // namespace posedb::storage
