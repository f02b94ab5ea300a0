#include "storage/pg_store.h"

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "storage/open_store.h"
#include "storage/pg_schema.h"
#include "tests/storage/migrated_blobs.h"
#include "tests/support/pg_sql.h"
#include "tests/support/test_postgres.h"

// What only the PostgreSQL store has: its schema_version table, its URLs. The store and queue
// behaviour both backends share is tests/storage/store_test.cc.
namespace posedb::storage {
namespace {

class PgStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    POSEDB_SKIP_WITHOUT_TEST_POSTGRES();
    url_ = testing::TestPostgresUrl();
    schema_ = NewId("t");
  }
  void TearDown() override {
    if (!schema_.empty()) {
      EXPECT_TRUE(DropPostgresSchema(url_, schema_).ok());
    }
  }

  // Runs SQL in the test's schema; the first value, or "".
  std::string Sql(const std::string& sql) { return testing::PgSql(url_, schema_, sql); }

  core::Result<std::unique_ptr<Store>> Open() {
    PgOptions options;
    options.schema = schema_;
    return OpenPostgresStore(url_, options);
  }

  std::string url_;
  std::string schema_;
};

TEST_F(PgStoreTest, AFreshSchemaIsMigratedToTheLatestVersionWithThePartialClaimIndex) {
  ASSERT_TRUE(Open().ok());
  EXPECT_EQ(Sql("SELECT version FROM schema_version"), std::to_string(PgLatestSchemaVersion()));
  EXPECT_EQ(Sql("SELECT COUNT(*) FROM schema_version"), "1");
  EXPECT_EQ(Sql("SELECT indexdef LIKE '%WHERE (state = ''queued''::text)' FROM pg_indexes WHERE "
                "indexname = 'jobs_queued' AND schemaname = current_schema()"),
            "t");
  // Opening again migrates nothing and keeps one version row.
  ASSERT_TRUE(Open().ok());
  EXPECT_EQ(Sql("SELECT COUNT(*) FROM schema_version"), "1");
}

TEST_F(PgStoreTest, ADatabaseFromANewerBinaryRefusesToOpen) {
  ASSERT_TRUE(Open().ok());
  Sql("UPDATE schema_version SET version = " + std::to_string(PgLatestSchemaVersion() + 1));
  auto store = Open();
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().reason(), "schema_too_new");
}

TEST_F(PgStoreTest, BlobsRoundTripByteForByte) {
  auto store = Open();
  ASSERT_TRUE(store.ok()) << store.status();
  std::string bytes;
  for (int i = 0; i < 3 << 20; ++i) bytes.push_back(static_cast<char>((i * 131) & 0xff));
  NewModel in;
  in.model.id = NewId("m");
  in.model.name = "big";
  in.model.format = "stl";
  in.model.unit = "mm";
  in.model.options_json = "{}";
  in.model.sha256 = "sha";
  in.original = bytes;
  in.job.id = NewId("j");
  in.job.model_id = in.model.id;
  ASSERT_TRUE((*store)->CreateModel(in).ok());
  EXPECT_EQ(*(*store)->GetOriginal(in.model.id), bytes);
  EXPECT_EQ(Sql("SELECT length(bytes) FROM blobs"), std::to_string(bytes.size()));
}

// Migration 2: the bytes of a version-1 schema move into the blob table under their own
// hashes (a stale stored hash is corrected), identical pictures into one row; foreign keys
// then refuse a reference to no blob.
TEST_F(PgStoreTest, BytesOfAVersion1SchemaMoveIntoBlobsUnderTheirOwnHashes) {
  testing::PgSql(url_, "public", "CREATE SCHEMA " + schema_);
  Sql(std::string(PgMigrations()[0]) +
      "CREATE TABLE schema_version (version INTEGER NOT NULL);"
      "INSERT INTO schema_version VALUES (1);"
      "INSERT INTO models (id, name, status, format, unit, options_json, sha256, size_bytes, "
      "original, created_ms, updated_ms) VALUES ('m_old', 'old', 'ready', 'stl', 'mm', '{}', "
      "'stale', 3, '\\x010203', 1, 1);"
      "INSERT INTO renders VALUES ('m_old', 0, 'mask', '\\x89504e47', 'h', 4, 4, 1, 0, 0);"
      "INSERT INTO renders VALUES ('m_old', 1, 'mask', '\\x89504e47', 'h', 4, 4, 1, 0, 0);"
      "INSERT INTO match_index VALUES ('m_old', 2, 'src', '\\xaabb', 1);");
  auto store = Open();
  ASSERT_TRUE(store.ok()) << store.status();
  testing::ExpectMigratedBlobs(**store);
  EXPECT_EQ(Sql("SELECT COUNT(*) FROM blobs"), "3");
  EXPECT_THROW(Sql("INSERT INTO renders (model_id, pose_index, kind, sha256, width, height, "
                   "px_per_mm, origin_u, origin_v) VALUES ('m_old', 2, 'mask', 'none', 1, 1, 1, "
                   "0, 0)"),
               std::runtime_error);
  ASSERT_TRUE((*store)->DeleteModel("m_old").ok());
  EXPECT_EQ(Sql("SELECT COUNT(*) FROM blobs"), "0");
}

// Changes seen by another process's follower: every change a store commits reaches the
// other store's follower (a camera created, a model's poses job finished), in commit order,
// and none reaches its own.
TEST_F(PgStoreTest, ChangeNoticesReachTheOtherStoresFollowersButNotTheirOwn) {
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a.ok() && b.ok());
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::string> seen_by_a;
  std::vector<std::string> seen_by_b;
  const auto recorder = [&](std::vector<std::string>* seen) {
    return [&, seen](const Change& change) {
      std::lock_guard<std::mutex> lock(mu);
      seen->push_back((change.kind == ChangeKind::kCamera ? "camera " : "model ") + change.id);
      cv.notify_all();
    };
  };
  auto follow_a = (*a)->FollowChanges(recorder(&seen_by_a));
  auto follow_b = (*b)->FollowChanges(recorder(&seen_by_b));
  ASSERT_TRUE(follow_a.ok() && follow_b.ok()) << follow_a.status() << follow_b.status();

  // A: a camera, then a model whose poses job it completes.
  ASSERT_TRUE((*a)->CreateCamera({"c_1", "cell", "{}", 1, 1}).ok());
  NewModel in;
  in.model.id = "m_1";
  in.model.name = "part";
  in.model.format = "stl";
  in.model.unit = "mm";
  in.model.options_json = "{}";
  in.model.sha256 = "sha";
  in.original = "solid";
  in.job.id = "j_1";
  in.job.model_id = "m_1";
  ASSERT_TRUE((*a)->CreateModel(in).ok());
  auto lease = (*a)->ClaimJob("w", 1, 10'000);
  ASSERT_TRUE(lease.ok() && lease->has_value());
  PosesJobResults results;
  results.job_result_json = "{}";
  ASSERT_TRUE((*a)->CompletePosesJob(**lease, results, 2).ok());
  // B: a camera changed, the marker that A's follower has seen all it will see of B.
  CameraRecord renamed{"c_1", "cell-2", "{}", 1, 3};
  ASSERT_TRUE((*b)->UpdateCamera(renamed).ok());

  std::unique_lock<std::mutex> lock(mu);
  const bool arrived = cv.wait_for(lock, std::chrono::seconds(30),
                                   [&] { return seen_by_b.size() >= 2 && !seen_by_a.empty(); });
  ASSERT_TRUE(arrived) << seen_by_a.size() << " " << seen_by_b.size();
  EXPECT_EQ(seen_by_b, (std::vector<std::string>{"camera c_1", "model m_1"}));
  EXPECT_EQ(seen_by_a, (std::vector<std::string>{"camera c_1"}));
}

NewModel QueuedModel(const std::string& id) {
  NewModel in;
  in.model.id = id;
  in.model.name = "part";
  in.model.format = "stl";
  in.model.unit = "mm";
  in.model.options_json = "{\"id\":\"" + id + "\"}";
  in.model.sha256 = "sha-" + id;
  in.original = "solid";
  in.job.id = "j" + id;
  in.job.model_id = id;
  return in;
}

// Counts the wake-ups a store's queue follower delivers, and waits for more.
class WakeCounter {
 public:
  std::function<void()> Callback() {
    return [this] {
      std::lock_guard<std::mutex> lock(mu_);
      ++wakes_;
      cv_.notify_all();
    };
  }
  int wakes() {
    std::lock_guard<std::mutex> lock(mu_);
    return wakes_;
  }
  // Whether the count passes `before` within 10 s.
  bool WaitBeyond(int before) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return wakes_ > before; });
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int wakes_ = 0;
};

// Worker wake-ups (issue 17): a job queued through one store, and jobs another store's rescue
// or release puts back, wake the idle workers following the queue through any store; a
// listening connection the server ends wakes them once it is back (the jobs queued in the gap
// sent notices nobody heard).
TEST_F(PgStoreTest, QueueNoticesWakeTheFollowersOfEveryStoreAndSoDoesAReconnection) {
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a.ok() && b.ok());
  WakeCounter woken;
  auto follower = (*a)->FollowQueue(woken.Callback());
  ASSERT_TRUE(follower.ok()) << follower.status();

  ASSERT_TRUE((*b)->CreateModel(QueuedModel("m_1")).ok());
  ASSERT_TRUE(woken.WaitBeyond(0)) << "an upload through B did not wake A's follower";

  int before = woken.wakes();
  JobRecord drop;
  drop.id = "j_drop";
  drop.type = JobType::kDrops;
  drop.model_id = "m_1";
  ASSERT_TRUE((*b)->EnqueueJob(drop).ok());
  ASSERT_TRUE(woken.WaitBeyond(before)) << "a job queued through B did not wake A's follower";

  // B claims both jobs and loses them: its rescue puts them back, and A hears of it.
  for (int i = 0; i < 2; ++i) {
    auto lease = (*b)->ClaimJob("w", 1, 10);
    ASSERT_TRUE(lease.ok() && lease->has_value());
  }
  before = woken.wakes();
  ASSERT_EQ(*(*b)->RequeueExpired(100), 2);
  ASSERT_TRUE(woken.WaitBeyond(before)) << "the rescue of two jobs did not wake A's follower";

  // The server ends A's listening connection: A listens again and wakes its workers, and
  // the next job wakes them as before.
  before = woken.wakes();
  EXPECT_EQ(Sql("SELECT bool_and(pg_terminate_backend(pid)) FROM pg_stat_activity WHERE query = "
                "'LISTEN \"posedb.jobs:" +
                schema_ + "\"'"),
            "t");
  ASSERT_TRUE(woken.WaitBeyond(before)) << "no wake-up after the reconnection";
  before = woken.wakes();
  ASSERT_TRUE((*b)->CreateModel(QueuedModel("m_2")).ok());
  ASSERT_TRUE(woken.WaitBeyond(before)) << "no wake-up from the listening connection made again";
}

// One maintenance leader (issue 17): of two stores on one schema exactly one leads, and
// keeps leading when asked again; when its connection ends (its process died, here: the
// server terminates it), the other takes over, and the first does not lead any more.
TEST_F(PgStoreTest, OneStoreLeadsTheMaintenanceAndAnotherTakesOverWhenItsConnectionEnds) {
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(*(*a)->LeadMaintenance(std::chrono::minutes(1)));
  EXPECT_FALSE(*(*b)->LeadMaintenance(std::chrono::minutes(1)));
  EXPECT_TRUE(*(*a)->LeadMaintenance(std::chrono::minutes(1)));
  EXPECT_FALSE(*(*b)->LeadMaintenance(std::chrono::minutes(1)));
  EXPECT_EQ(Sql("SELECT COUNT(*) FROM pg_locks WHERE locktype = 'advisory' AND granted AND objid "
                "= hashtext('posedb.maintenance:" +
                schema_ + "')::oid"),
            "1");

  EXPECT_EQ(Sql("SELECT bool_and(pg_terminate_backend(pid)) FROM pg_locks WHERE locktype = "
                "'advisory' AND objid = hashtext('posedb.maintenance:" +
                schema_ + "')::oid"),
            "t");
  bool b_leads = false;
  for (int i = 0; i < 100 && !b_leads; ++i) {
    auto lead = (*b)->LeadMaintenance(std::chrono::minutes(1));
    b_leads = lead.ok() && *lead;
    if (!b_leads) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(b_leads) << "B did not take over within 5 s";
  auto a_leads = (*a)->LeadMaintenance(std::chrono::minutes(1));
  EXPECT_FALSE(a_leads.ok() && *a_leads) << "A still leads after its connection ended";
  // A's next question finds the lock taken.
  a_leads = (*a)->LeadMaintenance(std::chrono::minutes(1));
  EXPECT_TRUE(a_leads.ok() && !*a_leads) << a_leads.status();
}

// A leader that stops asking (its process frozen by SIGSTOP, here: A simply does not ask)
// loses the leadership once its lapse has passed, and B takes over; A, asking again when it
// runs again, learns that it does not lead.
TEST_F(PgStoreTest, ALeaderThatStopsAskingLosesTheLeadershipAfterItsLapse) {
  const auto lapse = std::chrono::milliseconds(400);
  auto a = Open();
  auto b = Open();
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(*(*a)->LeadMaintenance(lapse));
  std::this_thread::sleep_for(lapse / 4);
  EXPECT_TRUE(*(*a)->LeadMaintenance(lapse)) << "asking within the lapse keeps the leadership";
  EXPECT_FALSE(*(*b)->LeadMaintenance(lapse));
  bool b_leads = false;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 100 && !b_leads; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    auto lead = (*b)->LeadMaintenance(lapse);
    b_leads = lead.ok() && *lead;
  }
  const auto waited = std::chrono::steady_clock::now() - start;
  EXPECT_TRUE(b_leads) << "B did not take over within 5 s";
  EXPECT_GE(waited, lapse / 2) << "B took over before A's lapse";
  auto a_leads = (*a)->LeadMaintenance(lapse);
  EXPECT_FALSE(a_leads.ok() && *a_leads) << "A still leads after its lapse";
  a_leads = (*a)->LeadMaintenance(lapse);
  EXPECT_TRUE(a_leads.ok() && !*a_leads) << a_leads.status();
}

TEST_F(PgStoreTest, AnUnreachableServerIsBusyAndItsPasswordIsNotShown) {
  schema_.clear();
  auto store = OpenStore("postgresql://posedb:secret@/postgres?host=/nonexistent");
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), core::StatusCode::kUnavailable);
  EXPECT_EQ(store.status().message().find("secret"), std::string::npos) << store.status();
  EXPECT_TRUE(IsPostgresUrl("postgres://u@h/db"));
  EXPECT_FALSE(IsPostgresUrl("./posedb.sqlite"));
  EXPECT_EQ(DisplayName("postgresql://u:pw@h/db"), "postgresql://u:***@h/db");
}

}  // namespace
}  // namespace posedb::storage
