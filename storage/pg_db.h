#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "core/result.h"

struct pg_conn;
struct pg_result;

// A thin RAII layer over libpq: connections, named prepared statements, parameters (bytea sent
// binary, the rest as text) and results in binary format, errors as Status by SQLSTATE.
// Internal to storage/. A Connection is used by one thread at a time.
namespace posedb::storage::pg {

// The parameters of one statement, $1 first.
class Params {
 public:
  Params& Add(std::string_view text);
  Params& Add(const char* text) { return Add(std::string_view(text)); }
  Params& Add(const std::string& text) { return Add(std::string_view(text)); }
  Params& Add(std::int64_t value);
  Params& Add(int value) { return Add(static_cast<std::int64_t>(value)); }
  Params& Add(double value);
  Params& Add(bool value);
  Params& AddBytes(std::string_view bytes);  // bytea, sent in binary
  Params& AddNull();

 private:
  friend class Connection;
  std::vector<std::string> values_;
  std::vector<bool> null_;
  std::vector<int> formats_;
};

// A result, every column in binary format.
class Rows {
 public:
  explicit Rows(pg_result* result) : result_(result) {}
  Rows(Rows&& other) noexcept : result_(other.result_) { other.result_ = nullptr; }
  Rows& operator=(Rows&&) = delete;
  Rows(const Rows&) = delete;
  ~Rows();

  int size() const;
  bool empty() const { return size() == 0; }
  // Rows changed by an INSERT, UPDATE or DELETE without RETURNING.
  std::int64_t Affected() const;

  // Readers by the column's type (int2/4/8, float8, bool, text, bytea); NULL reads as 0 or "".
  std::int64_t Int(int row, int column) const;
  double Double(int row, int column) const;
  bool Bool(int row, int column) const;
  std::string Text(int row, int column) const;
  std::string Bytes(int row, int column) const { return Text(row, column); }
  bool IsNull(int row, int column) const;

 private:
  pg_result* result_;
};

class Connection {
 public:
  // Connects with a libpq connection string or URL; `schema`, when given, is created if
  // missing and made the search path.
  static core::Result<std::unique_ptr<Connection>> Open(const std::string& url,
                                                        const std::string& schema);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Runs SQL without parameters (several statements allowed).
  core::Status Execute(std::string_view sql);
  // Runs the named statement, preparing it on this connection at its first use.
  core::Result<Rows> Run(std::string_view name, std::string_view sql, const Params& params);

  // LISTENs on `channel` (any text; quoted as an identifier).
  core::Status Listen(const std::string& channel);
  // Waits up to `timeout_ms` for notifications on the channels listened to and returns their
  // payloads (none after the timeout); an error when the connection broke.
  core::Result<std::vector<std::string>> Notifications(int timeout_ms);

  // False once the server went away or the connection is inside a transaction: such a
  // connection goes back to no pool.
  bool Reusable() const;

 private:
  explicit Connection(pg_conn* conn) : conn_(conn) {}
  core::Status Check(pg_result* result, std::string_view what);
  pg_conn* conn_;
  std::unordered_set<std::string> prepared_;
};

// BEGIN ... COMMIT, rolled back unless Commit() succeeds.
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

// `url` with any password replaced by "***", for messages and logs.
std::string RedactedUrl(const std::string& url);

}  // namespace posedb::storage::pg
