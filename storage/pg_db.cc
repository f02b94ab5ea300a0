#include "storage/pg_db.h"

#include <libpq-fe.h>
#include <poll.h>

#include <bit>
#include <charconv>
#include <cstring>

namespace posedb::storage::pg {
namespace {

// The type OIDs of the columns posedb reads (catalog/pg_type.dat; fixed since PostgreSQL 7).
constexpr Oid kBoolOid = 16;
constexpr Oid kInt8Oid = 20;
constexpr Oid kInt2Oid = 21;
constexpr Oid kInt4Oid = 23;
constexpr Oid kFloat4Oid = 700;
constexpr Oid kFloat8Oid = 701;

std::uint64_t BigEndian(const char* bytes, int size) {
  std::uint64_t value = 0;
  for (int i = 0; i < size; ++i) value = (value << 8) | static_cast<unsigned char>(bytes[i]);
  return value;
}

// SQLSTATEs in canonical terms (docs/STYLE.md rule 13), as storage/sqlite_db.cc maps SQLite's
// result codes: what a retry may cure is kUnavailable "busy".
core::Status StatusFor(std::string_view state, std::string message) {
  const std::string_view cls = state.substr(0, std::min<std::size_t>(2, state.size()));
  if (state == "40001" || state == "40P01" || state == "55P03" || cls == "08" || cls == "57" ||
      state == "53300") {
    return core::UnavailableError("busy", std::move(message));
  }
  if (state == "53100") return core::DiskFullError("disk_full", std::move(message));
  if (cls == "53") return core::UnavailableError("busy", std::move(message));
  if (cls == "23") return core::AlreadyExistsError("constraint", std::move(message));
  if (state == "XX001" || state == "XX002") {
    return core::DataLossError("corrupt", std::move(message));
  }
  if (state == "25006" || state == "42501") {
    return core::FailedPreconditionError("cannot_write", std::move(message));
  }
  if (state == "22021" || state == "22P05") {
    return core::InvalidArgumentError("encoding", std::move(message));
  }
  return core::InternalError("postgresql", std::move(message));
}

std::string Trimmed(const char* text) {
  std::string s = text != nullptr ? text : "";
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

void IgnoreNotice(void*, const char*) {}

}  // namespace

// Params.

Params& Params::Add(std::string_view text) {
  values_.emplace_back(text);
  null_.push_back(false);
  formats_.push_back(0);
  return *this;
}

Params& Params::Add(std::int64_t value) { return Add(std::string_view(std::to_string(value))); }

Params& Params::Add(double value) {
  // The shortest text that reads back as the same double.
  char buffer[64];
  const auto end = std::to_chars(buffer, buffer + sizeof(buffer), value).ptr;
  return Add(std::string_view(buffer, static_cast<std::size_t>(end - buffer)));
}

Params& Params::Add(bool value) { return Add(std::string_view(value ? "true" : "false")); }

Params& Params::AddBytes(std::string_view bytes) {
  values_.emplace_back(bytes);
  null_.push_back(false);
  formats_.push_back(1);
  return *this;
}

Params& Params::AddNull() {
  values_.emplace_back();
  null_.push_back(true);
  formats_.push_back(0);
  return *this;
}

// Rows.

Rows::~Rows() { PQclear(result_); }

int Rows::size() const { return PQntuples(result_); }

std::int64_t Rows::Affected() const {
  const char* n = PQcmdTuples(result_);
  return n != nullptr && *n != '\0' ? std::stoll(n) : 0;
}

bool Rows::IsNull(int row, int column) const { return PQgetisnull(result_, row, column) != 0; }

std::int64_t Rows::Int(int row, int column) const {
  if (IsNull(row, column)) return 0;
  const char* v = PQgetvalue(result_, row, column);
  switch (PQftype(result_, column)) {
    case kInt8Oid:
      return static_cast<std::int64_t>(BigEndian(v, 8));
    case kInt4Oid:
      return static_cast<std::int32_t>(BigEndian(v, 4));
    case kInt2Oid:
      return static_cast<std::int16_t>(BigEndian(v, 2));
    case kBoolOid:
      return v[0] != 0 ? 1 : 0;
    default:
      return static_cast<std::int64_t>(Double(row, column));
  }
}

double Rows::Double(int row, int column) const {
  if (IsNull(row, column)) return 0;
  const char* v = PQgetvalue(result_, row, column);
  switch (PQftype(result_, column)) {
    case kFloat8Oid:
      return std::bit_cast<double>(BigEndian(v, 8));
    case kFloat4Oid:
      return std::bit_cast<float>(static_cast<std::uint32_t>(BigEndian(v, 4)));
    case kInt8Oid:
    case kInt4Oid:
    case kInt2Oid:
    case kBoolOid:
      return static_cast<double>(Int(row, column));
    default:
      return 0;
  }
}

bool Rows::Bool(int row, int column) const { return Int(row, column) != 0; }

std::string Rows::Text(int row, int column) const {
  if (IsNull(row, column)) return "";
  return std::string(PQgetvalue(result_, row, column),
                     static_cast<std::size_t>(PQgetlength(result_, row, column)));
}

// Connection.

core::Result<std::unique_ptr<Connection>> Connection::Open(const std::string& url,
                                                           const std::string& schema) {
  pg_conn* raw = PQconnectdb(url.c_str());
  if (raw == nullptr) return core::UnavailableError("busy", "libpq: out of memory");
  std::unique_ptr<Connection> db(new Connection(raw));
  if (PQstatus(raw) != CONNECTION_OK) {
    return core::UnavailableError(
        "busy", "cannot connect to " + RedactedUrl(url) + ": " + Trimmed(PQerrorMessage(raw)));
  }
  PQsetNoticeProcessor(raw, IgnoreNotice, nullptr);
  // A writer waits for a row lock at most as long as a SQLite writer waits for its file lock
  // (SqliteOptions::busy_timeout_ms), then the caller sees "busy".
  POSEDB_RETURN_IF_ERROR(db->Execute("SET lock_timeout = '5s'; SET TIME ZONE 'UTC'"));
  if (!schema.empty()) {
    char* quoted = PQescapeIdentifier(raw, schema.data(), schema.size());
    if (quoted == nullptr) {
      return core::InvalidArgumentError("schema", "bad schema name " + schema);
    }
    const std::string name = quoted;
    PQfreemem(quoted);
    POSEDB_RETURN_IF_ERROR(
        db->Execute("CREATE SCHEMA IF NOT EXISTS " + name + "; SET search_path TO " + name));
  }
  return db;
}

Connection::~Connection() { PQfinish(conn_); }

core::Status Connection::Check(pg_result* result, std::string_view what) {
  const ExecStatusType status = result != nullptr ? PQresultStatus(result) : PGRES_FATAL_ERROR;
  if (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK) return core::OkStatus();
  const char* state = result != nullptr ? PQresultErrorField(result, PG_DIAG_SQLSTATE) : nullptr;
  std::string message = std::string(what) + ": " +
                        Trimmed(result != nullptr ? PQresultErrorMessage(result) : nullptr);
  if (result == nullptr || message.size() <= what.size() + 2) {
    message = std::string(what) + ": " + Trimmed(PQerrorMessage(conn_));
  }
  PQclear(result);
  // No SQLSTATE: the connection itself failed (the server went away).
  if (state == nullptr) return core::UnavailableError("busy", std::move(message));
  return StatusFor(state, std::move(message));
}

core::Status Connection::Execute(std::string_view sql) {
  const std::string text(sql);
  pg_result* result = PQexec(conn_, text.c_str());
  POSEDB_RETURN_IF_ERROR(Check(result, "execute"));
  PQclear(result);
  return core::OkStatus();
}

core::Result<Rows> Connection::Run(std::string_view name, std::string_view sql,
                                   const Params& params) {
  std::string key(name);
  if (!prepared_.contains(key)) {
    const std::string text(sql);
    pg_result* prepared = PQprepare(conn_, key.c_str(), text.c_str(), 0, nullptr);
    POSEDB_RETURN_IF_ERROR(Check(prepared, "prepare " + key));
    PQclear(prepared);
    prepared_.insert(key);
  }
  const int n = static_cast<int>(params.values_.size());
  std::vector<const char*> values(n);
  std::vector<int> lengths(n);
  for (int i = 0; i < n; ++i) {
    values[i] = params.null_[i] ? nullptr : params.values_[i].data();
    lengths[i] = static_cast<int>(params.values_[i].size());
  }
  pg_result* result = PQexecPrepared(conn_, key.c_str(), n, values.data(), lengths.data(),
                                     params.formats_.data(), /*resultFormat=*/1);
  POSEDB_RETURN_IF_ERROR(Check(result, key));
  return Rows(result);
}

core::Status Connection::Listen(const std::string& channel) {
  char* quoted = PQescapeIdentifier(conn_, channel.data(), channel.size());
  if (quoted == nullptr) return core::InvalidArgumentError("channel", "bad channel " + channel);
  const std::string sql = std::string("LISTEN ") + quoted;
  PQfreemem(quoted);
  return Execute(sql);
}

core::Result<std::vector<std::string>> Connection::Notifications(int timeout_ms) {
  std::vector<std::string> payloads;
  const auto drain = [&] {
    while (PGnotify* notify = PQnotifies(conn_)) {
      payloads.emplace_back(notify->extra != nullptr ? notify->extra : "");
      PQfreemem(notify);
    }
  };
  drain();
  if (!payloads.empty()) return payloads;
  pollfd fd{PQsocket(conn_), POLLIN, 0};
  if (fd.fd < 0) return core::UnavailableError("busy", "the connection is closed");
  if (poll(&fd, 1, timeout_ms) > 0 && PQconsumeInput(conn_) == 0) {
    return core::UnavailableError("busy", "listen: " + Trimmed(PQerrorMessage(conn_)));
  }
  if (PQstatus(conn_) != CONNECTION_OK) {
    return core::UnavailableError("busy", "listen: the server went away");
  }
  drain();
  return payloads;
}

bool Connection::Reusable() const {
  return PQstatus(conn_) == CONNECTION_OK && PQtransactionStatus(conn_) == PQTRANS_IDLE;
}

// Transaction.

core::Result<Transaction> Transaction::Begin(Connection& db) {
  POSEDB_RETURN_IF_ERROR(db.Execute("BEGIN"));
  return Transaction(&db);
}

Transaction::~Transaction() {
  if (db_ != nullptr) (void)db_->Execute("ROLLBACK");
}

core::Status Transaction::Commit() {
  Connection* db = db_;
  db_ = nullptr;
  return db->Execute("COMMIT");
}

std::string RedactedUrl(const std::string& url) {
  const std::size_t scheme = url.find("://");
  if (scheme == std::string::npos) return url;
  const std::size_t at = url.find('@', scheme + 3);
  const std::size_t colon = url.find(':', scheme + 3);
  if (at == std::string::npos || colon == std::string::npos || colon > at) return url;
  return url.substr(0, colon + 1) + "***" + url.substr(at);
}

}  // namespace posedb::storage::pg
