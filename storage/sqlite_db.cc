#include "storage/sqlite_db.h"

#include <sqlite3.h>

#include "core/sha256.h"

namespace posedb::storage::sqlite {
namespace {

// sha256_hex(blob): the SHA-256 of a value's bytes as lower-case hex, for the migration that
// moves stored bytes into the content-addressed blob table (storage/schema.cc, version 6).
void Sha256HexFunction(sqlite3_context* context, int, sqlite3_value** argv) {
  const auto* bytes = static_cast<const char*>(sqlite3_value_blob(argv[0]));
  const int size = sqlite3_value_bytes(argv[0]);
  const std::string hex = core::Sha256Hex(std::string_view(bytes, static_cast<std::size_t>(size)));
  sqlite3_result_text(context, hex.data(), static_cast<int>(hex.size()), SQLITE_TRANSIENT);
}

// SQLite's result codes in canonical terms (docs/STYLE.md rule 13).
core::Status StatusFor(int code, std::string message) {
  switch (code & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return core::UnavailableError("busy", std::move(message));
    case SQLITE_FULL:
      return core::DiskFullError("disk_full", std::move(message));
    case SQLITE_IOERR:
      if (code == SQLITE_IOERR_WRITE || code == SQLITE_IOERR_FSYNC) {
        return core::DiskFullError("disk_full", std::move(message));
      }
      return core::UnavailableError("io_error", std::move(message));
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return core::DataLossError("corrupt", std::move(message));
    case SQLITE_CONSTRAINT:
      return core::AlreadyExistsError("constraint", std::move(message));
    case SQLITE_READONLY:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
      return core::FailedPreconditionError("cannot_write", std::move(message));
    default:
      return core::InternalError("sqlite", std::move(message));
  }
}

}  // namespace

core::Result<std::unique_ptr<Connection>> Connection::Open(const std::string& path, int busy_ms) {
  sqlite3* raw = nullptr;
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string message = raw != nullptr ? sqlite3_errmsg(raw) : "out of memory";
    sqlite3_close(raw);
    return StatusFor(rc, "cannot open database " + path + ": " + message);
  }
  std::unique_ptr<Connection> db(new Connection(raw, busy_ms));
  sqlite3_extended_result_codes(raw, 1);
  sqlite3_busy_timeout(raw, busy_ms);
  // Incremental auto-vacuum lets a delete give its pages back to the file system (a full
  // disk, docs/RELIABILITY.md). It takes only in a new, empty file, so before WAL mode writes
  // the header; an older database keeps its mode and the statement changes nothing.
  POSEDB_RETURN_IF_ERROR(db->Execute("PRAGMA auto_vacuum=INCREMENTAL"));
  POSEDB_RETURN_IF_ERROR(db->Execute("PRAGMA journal_mode=WAL"));
  POSEDB_RETURN_IF_ERROR(db->Execute("PRAGMA synchronous=NORMAL"));
  // Checkpoints every 1 MiB of WAL (SQLite's default: 4 MiB), the size of the disk reserve
  // (storage/sqlite_reserve.h): on a full disk the pages past the file's end that the WAL
  // still holds must fit in the reserve for a delete's checkpoint to give any room back.
  POSEDB_RETURN_IF_ERROR(db->Execute("PRAGMA wal_autocheckpoint=256"));
  POSEDB_RETURN_IF_ERROR(db->Execute("PRAGMA foreign_keys=ON"));
  sqlite3_create_function_v2(raw, "sha256_hex", 1, SQLITE_UTF8 | SQLITE_DETERMINISTIC, nullptr,
                             Sha256HexFunction, nullptr, nullptr, nullptr);
  return db;
}

Connection::~Connection() { sqlite3_close_v2(db_); }

core::Status Connection::Execute(std::string_view sql) {
  char* error = nullptr;
  const std::string text(sql);
  const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &error);
  if (rc == SQLITE_OK) return core::OkStatus();
  std::string message = error != nullptr ? error : sqlite3_errstr(rc);
  sqlite3_free(error);
  return StatusFor(sqlite3_extended_errcode(db_), message);
}

core::Result<Statement> Connection::Prepare(std::string_view sql) {
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
  if (rc != SQLITE_OK) return LastError("prepare");
  return Statement(stmt, this);
}

std::int64_t Connection::Changes() const { return sqlite3_changes64(db_); }

core::Status Connection::CheckpointWithoutWaiting() {
  sqlite3_busy_timeout(db_, 0);
  const int rc =
      sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr);
  sqlite3_busy_timeout(db_, busy_ms_);
  if (rc == SQLITE_OK) return core::OkStatus();
  return LastError("checkpoint");
}

core::Status Connection::LastError(std::string_view what) const {
  return StatusFor(sqlite3_extended_errcode(db_), std::string(what) + ": " + sqlite3_errmsg(db_));
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::Bind(int index, std::int64_t value) {
  sqlite3_bind_int64(stmt_, index, value);
  return *this;
}

Statement& Statement::Bind(int index, double value) {
  sqlite3_bind_double(stmt_, index, value);
  return *this;
}

Statement& Statement::Bind(int index, std::string_view text) {
  sqlite3_bind_text(stmt_, index, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  return *this;
}

Statement& Statement::BindBlob(int index, std::string_view bytes) {
  sqlite3_bind_blob64(stmt_, index, bytes.data(), bytes.size(), SQLITE_TRANSIENT);
  return *this;
}

core::Result<bool> Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return db_->LastError("step");
}

core::Status Statement::Run() {
  for (;;) {
    POSEDB_ASSIGN_OR_RETURN(const bool row, Step());
    if (!row) return core::OkStatus();
  }
}

std::int64_t Statement::Int(int column) const { return sqlite3_column_int64(stmt_, column); }
double Statement::Double(int column) const { return sqlite3_column_double(stmt_, column); }
bool Statement::IsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

std::string Statement::Text(int column) const {
  const unsigned char* text = sqlite3_column_text(stmt_, column);
  if (text == nullptr) return "";
  return std::string(reinterpret_cast<const char*>(text),
                     static_cast<size_t>(sqlite3_column_bytes(stmt_, column)));
}

std::string Statement::Blob(int column) const {
  const void* data = sqlite3_column_blob(stmt_, column);
  if (data == nullptr) return "";
  return std::string(static_cast<const char*>(data),
                     static_cast<size_t>(sqlite3_column_bytes(stmt_, column)));
}

core::Result<Transaction> Transaction::Begin(Connection& db) {
  POSEDB_RETURN_IF_ERROR(db.Execute("BEGIN IMMEDIATE"));
  return Transaction(&db);
}

Transaction::~Transaction() {
  if (db_ != nullptr) (void)db_->Execute("ROLLBACK");
}

core::Status Transaction::Commit() {
  core::Status status = db_->Execute("COMMIT");
  if (status.ok()) db_ = nullptr;
  return status;
}

}  // namespace posedb::storage::sqlite
