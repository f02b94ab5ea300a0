#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "core/result.h"

struct sqlite3;
struct sqlite3_stmt;

// A thin RAII layer over the SQLite C API: connections, prepared statements, errors as
// Status. Internal to storage/. A Connection is used by one thread at a time.
namespace posedb::storage::sqlite {

class Statement;

class Connection {
 public:
  // Opens (creating) `path` in WAL mode with foreign keys on, a busy timeout and (for a new
  // file) incremental auto-vacuum.
  static core::Result<std::unique_ptr<Connection>> Open(const std::string& path, int busy_ms);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  core::Status Execute(std::string_view sql);
  core::Result<Statement> Prepare(std::string_view sql);
  std::int64_t Changes() const;
  // Copies the WAL into the database and, when nothing reads it, empties the WAL file
  // (TRUNCATE), without waiting: with another reader or writer it does what it can and says
  // busy. The waiting modes would hold the write lock while readers finish.
  core::Status CheckpointWithoutWaiting();
  sqlite3* handle() { return db_; }

  // The Status for the last error on this connection, with `what` as context.
  core::Status LastError(std::string_view what) const;

 private:
  Connection(sqlite3* db, int busy_ms) : db_(db), busy_ms_(busy_ms) {}
  sqlite3* db_;
  const int busy_ms_;
};

class Statement {
 public:
  Statement(Statement&& other) noexcept : stmt_(other.stmt_), db_(other.db_) {
    other.stmt_ = nullptr;
  }
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  ~Statement();

  // Binds are 1-based, as in SQL.
  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, int value) { return Bind(index, static_cast<std::int64_t>(value)); }
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view text);
  Statement& BindBlob(int index, std::string_view bytes);

  // Steps once: true with a row, false when done; an error otherwise.
  core::Result<bool> Step();
  // Steps to completion (statements without rows).
  core::Status Run();

  std::int64_t Int(int column) const;
  double Double(int column) const;
  std::string Text(int column) const;
  std::string Blob(int column) const;
  bool IsNull(int column) const;

 private:
  friend class Connection;
  Statement(sqlite3_stmt* stmt, Connection* db) : stmt_(stmt), db_(db) {}
  sqlite3_stmt* stmt_;
  Connection* db_;
};

// BEGIN IMMEDIATE ... COMMIT, rolled back unless Commit() succeeds.
class Transaction {
 public:
  static core::Result<Transaction> Begin(Connection& db);
  Transaction(Transaction&& other) noexcept : db_(other.db_) { other.db_ = nullptr; }
  Transaction& operator=(Transaction&&) = delete;
  ~Transaction();
  core::Status Commit();

 private:
  explicit Transaction(Connection* db) : db_(db) {}
  Connection* db_;
};

}  // namespace posedb::storage::sqlite
