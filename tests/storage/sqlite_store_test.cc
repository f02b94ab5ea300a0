#include "storage/sqlite_store.h"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <set>

#include <gtest/gtest.h>

#include "core/sha256.h"
#include "storage/schema.h"
#include "tests/storage/migrated_blobs.h"
#include "tests/support/test_paths.h"

namespace posedb::storage {
namespace {

class SqliteStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.File("posedb.sqlite");
    auto store = OpenSqliteStore(path_);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = std::move(*store);
  }

  testing::TempDir dir_;
  std::string path_;
  std::unique_ptr<Store> store_;
};

// One host owns a SQLite file: every store leads its maintenance, and its workers poll (no
// queue notices), as before PostgreSQL came.
TEST_F(SqliteStoreTest, EveryStoreLeadsTheMaintenanceAndNoneSendsQueueNotices) {
  auto other = OpenSqliteStore(path_);
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_TRUE(*store_->LeadMaintenance(std::chrono::minutes(1)));
  EXPECT_TRUE(*(*other)->LeadMaintenance(std::chrono::minutes(1)));
  auto follower = store_->FollowQueue([] {});
  ASSERT_FALSE(follower.ok());
  EXPECT_EQ(follower.status().code(), core::StatusCode::kUnimplemented);
}

TEST_F(SqliteStoreTest, FreshDatabaseHasTheLatestUserVersion) {
  store_.reset();
  auto again = OpenSqliteStore(path_);
  ASSERT_TRUE(again.ok()) << again.status();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &stmt, nullptr);
  ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(stmt, 0), LatestSchemaVersion());
  sqlite3_finalize(stmt);
  sqlite3_close(db);
}

// A database file at schema `version` (the migrations up to it) holding `rows` (SQL); "" when
// it could not be made (the failure is recorded).
std::string DatabaseAtVersion(testing::TempDir& dir, int version, const std::string& rows) {
  const std::string path = dir.File("old.sqlite");
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  std::string sql;
  for (int v = 0; v < version; ++v) sql += Migrations()[v];
  sql += "PRAGMA user_version = " + std::to_string(version) + ";" + rows;
  const bool made = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK;
  EXPECT_TRUE(made) << sqlite3_errmsg(db);
  sqlite3_close(db);
  return made ? path : "";
}

// Migration 5: poses stored before the landing estimate were quasi-static; they read back
// with that number as probability_quasi_static and as both ends of their interval.
TEST(SqliteMigrationTest, PosesOfAVersion4DatabaseKeepTheirProbabilityAsQuasiStatic) {
  testing::TempDir dir;
  const char* rows =
      "INSERT INTO models (id, name, status, format, unit, options_json, sha256, size_bytes, "
      "original, pose_count, created_ms, updated_ms) VALUES ('m_old', 'old', 'ready', 'stl', "
      "'mm', '{}', 'abc', 3, x'010203', 1, 1, 1);"
      "INSERT INTO poses VALUES ('m_old', 0, 0.25, 0, 0, -1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, "
      "0, 0, 0, 1, 5, 30, 600, 0, 1, '{}');";
  const std::string path = DatabaseAtVersion(dir, 4, rows);
  ASSERT_FALSE(path.empty());
  auto store = OpenSqliteStore(path);
  ASSERT_TRUE(store.ok()) << store.status();
  auto poses = (*store)->ListPoses("m_old");
  ASSERT_TRUE(poses.ok()) << poses.status();
  ASSERT_EQ(poses->size(), 1u);
  EXPECT_EQ((*poses)[0].probability, 0.25);
  EXPECT_EQ((*poses)[0].probability_quasi_static, 0.25);
  EXPECT_EQ((*poses)[0].probability_ci95_lo, 0.25);
  EXPECT_EQ((*poses)[0].probability_ci95_hi, 0.25);
  // Migration 6 moved the upload into the blob table, under its own hash.
  auto original = (*store)->GetOriginal("m_old");
  ASSERT_TRUE(original.ok()) << original.status();
  EXPECT_EQ(*original, std::string("\x01\x02\x03"));
}

// Migration 6: the bytes of a version-5 database move into the blob table under their own
// hashes (a stale stored hash is corrected), identical pictures into one row.
TEST(SqliteMigrationTest, BytesOfAVersion5DatabaseMoveIntoBlobsUnderTheirOwnHashes) {
  testing::TempDir dir;
  const char* rows =
      "INSERT INTO models (id, name, status, format, unit, options_json, sha256, size_bytes, "
      "original, pose_count, created_ms, updated_ms) VALUES ('m_old', 'old', 'ready', 'stl', "
      "'mm', '{}', 'stale', 3, x'010203', 2, 1, 1);"
      "INSERT INTO renders VALUES ('m_old', 0, 'mask', x'89504e47', 'h', 4, 4, 1, 0, 0);"
      "INSERT INTO renders VALUES ('m_old', 1, 'mask', x'89504e47', 'h', 4, 4, 1, 0, 0);"
      "INSERT INTO match_index VALUES ('m_old', 2, 'src', x'aabb', 1);";
  const std::string path = DatabaseAtVersion(dir, 5, rows);
  ASSERT_FALSE(path.empty());
  auto store = OpenSqliteStore(path);
  ASSERT_TRUE(store.ok()) << store.status();
  testing::ExpectMigratedBlobs(**store);
  ASSERT_TRUE((*store)->DeleteModel("m_old").ok());
  EXPECT_EQ((*store)->GetBlob(core::Sha256Hex("\x89PNG")).status().code(),
            core::StatusCode::kNotFound);
}

TEST_F(SqliteStoreTest, DatabaseFromANewerBinaryRefusesToOpen) {
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  const std::string sql = "PRAGMA user_version = " + std::to_string(LatestSchemaVersion() + 1);
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  auto store = OpenSqliteStore(path_);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().reason(), "schema_too_new");
}

std::int64_t AllocatedBytes(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 0;
  return static_cast<std::int64_t>(st.st_blocks) * 512;
}

// A model with `bytes` of upload (incompressible, so its pages are its size).
NewModel ModelOfSize(size_t bytes) {
  NewModel in;
  in.model.id = in.job.model_id = in.model.sha256 = NewId("m");
  in.job.id = NewId("j");
  std::uint32_t x = 12345;
  in.original.resize(bytes);
  for (char& c : in.original) c = static_cast<char>((x = x * 1664525u + 1013904223u) >> 24);
  in.model.size_bytes = static_cast<std::int64_t>(bytes);
  return in;
}

// Issue 19: deletes hand their pages back to the file system (incremental auto-vacuum and a
// truncated WAL), and a reserve of room is kept beside the database for deletes on a full
// disk (tests/fault/disk_full.sh fills one).
TEST_F(SqliteStoreTest, DeletingAModelShrinksTheDatabaseAndItsWalByItsSize) {
  constexpr size_t kUpload = 4 << 20;
  const auto kept = store_->CreateModel(ModelOfSize(64 << 10));
  const auto big = store_->CreateModel(ModelOfSize(kUpload));
  ASSERT_TRUE(kept.ok() && big.ok());
  ASSERT_TRUE(store_->Checkpoint().ok());
  const std::int64_t before = AllocatedBytes(path_) + AllocatedBytes(path_ + "-wal");
  ASSERT_TRUE(store_->DeleteModel(big->model.id).ok());
  const std::int64_t after = AllocatedBytes(path_) + AllocatedBytes(path_ + "-wal");
  EXPECT_GE(before - after, static_cast<std::int64_t>(kUpload)) << before << " -> " << after;
  EXPECT_TRUE(store_->GetModel(kept->model.id).ok());
  EXPECT_EQ(AllocatedBytes(path_ + "-reserve"), SqliteOptions{}.reserve_bytes);
}

// Issue 19: SQLite rewrites a whole row on UPDATE; with the upload in the model's row every
// claim (and every end of a job) copied it into the WAL under the write lock, which a niced
// worker under load held for seconds (FaultDrain: a claim at SIGTERM waited 9 s). The upload
// is a row of the blob table now (schema 6), and the model's row holds its hash.
TEST_F(SqliteStoreTest, ClaimingTheJobOfALargeUploadWritesLittleToTheWal) {
  constexpr size_t kUpload = 4 << 20;
  ASSERT_TRUE(store_->CreateModel(ModelOfSize(kUpload)).ok());
  ASSERT_TRUE(store_->Checkpoint().ok());
  ASSERT_EQ(AllocatedBytes(path_ + "-wal"), 0);
  auto lease = store_->ClaimJob("worker", 1000, 60000);
  ASSERT_TRUE(lease.ok() && lease->has_value()) << lease.status();
  EXPECT_LT(AllocatedBytes(path_ + "-wal"), 256 << 10);
  auto original = store_->GetOriginal((*lease)->job.model_id);
  ASSERT_TRUE(original.ok());
  EXPECT_EQ(original->size(), kUpload);
}

TEST_F(SqliteStoreTest, TheReserveComesBackWhenRemoved) {
  const std::string reserve = path_ + "-reserve";
  ASSERT_EQ(AllocatedBytes(reserve), SqliteOptions{}.reserve_bytes);
  ASSERT_EQ(::unlink(reserve.c_str()), 0);
  store_.reset();
  auto again = OpenSqliteStore(path_);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(AllocatedBytes(reserve), SqliteOptions{}.reserve_bytes);
}

TEST(NewIdTest, IdsArePrefixedAndDistinct) {
  std::set<std::string> ids;
  for (int i = 0; i < 1000; ++i) ids.insert(NewId("m"));
  EXPECT_EQ(ids.size(), 1000u);
  EXPECT_EQ(ids.begin()->substr(0, 2), "m_");
  EXPECT_EQ(ids.begin()->size(), 18u);
}

}  // namespace
}  // namespace posedb::storage
