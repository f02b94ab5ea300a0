#include "storage/sqlite_backup.h"

#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <memory>

namespace posedb::storage {
namespace {

struct Closer {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using Handle = std::unique_ptr<sqlite3, Closer>;

core::Status Open(const std::string& path, int flags, Handle* out) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  out->reset(raw);
  if (rc != SQLITE_OK) {
    return core::FailedPreconditionError(
        "cannot_open", "cannot open " + path + ": " + (raw ? sqlite3_errmsg(raw) : "no memory"));
  }
  sqlite3_busy_timeout(raw, 5000);
  return core::OkStatus();
}

}  // namespace

core::Status BackupDatabase(const std::string& db_path, const std::string& out_path) {
  if (std::filesystem::exists(out_path)) {
    return core::AlreadyExistsError("exists", out_path + " exists already; choose a new file");
  }
  Handle source, target;
  POSEDB_RETURN_IF_ERROR(Open(db_path, SQLITE_OPEN_READONLY, &source));
  POSEDB_RETURN_IF_ERROR(Open(out_path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, &target));
  sqlite3_backup* backup = sqlite3_backup_init(target.get(), "main", source.get(), "main");
  if (backup == nullptr) {
    return core::InternalError("backup", std::string("backup: ") + sqlite3_errmsg(target.get()));
  }
  // Copy in chunks of pages and yield between them: a busy writer keeps going.
  int rc;
  do {
    rc = sqlite3_backup_step(backup, 256);
    if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) sqlite3_sleep(5);
  } while (rc == SQLITE_OK || rc == SQLITE_BUSY || rc == SQLITE_LOCKED);
  sqlite3_backup_finish(backup);
  if (rc != SQLITE_DONE) {
    std::filesystem::remove(out_path);
    return rc == SQLITE_FULL
               ? core::DiskFullError("disk_full", "the disk is full: no backup written")
               : core::InternalError("backup", std::string("backup failed: ") + sqlite3_errstr(rc));
  }
  target.reset();
  return CheckIntegrity(out_path);
}

core::Status CheckIntegrity(const std::string& path) {
  Handle db;
  POSEDB_RETURN_IF_ERROR(Open(path, SQLITE_OPEN_READONLY, &db));
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db.get(), "PRAGMA integrity_check", -1, &stmt, nullptr) != SQLITE_OK) {
    return core::DataLossError("corrupt",
                               std::string("integrity check: ") + sqlite3_errmsg(db.get()));
  }
  std::string first;
  if (sqlite3_step(stmt) == SQLITE_ROW) {
    const unsigned char* text = sqlite3_column_text(stmt, 0);
    first = text ? reinterpret_cast<const char*>(text) : "";
  }
  sqlite3_finalize(stmt);
  if (first != "ok") return core::DataLossError("corrupt", path + ": " + first);
  return core::OkStatus();
}

}  // namespace posedb::storage
