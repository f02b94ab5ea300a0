#include "storage/sqlite_to_pg.h"

#include <sqlite3.h>

#include <charconv>
#include <filesystem>
#include <memory>
#include <string_view>

#include "core/sha256.h"
#include "storage/pg_db.h"
#include "storage/pg_store.h"
#include "storage/sqlite_db.h"
#include "storage/sqlite_store.h"

namespace posedb::storage {
namespace {

// The tables in an order their foreign keys allow, each with its key order on either side:
// PostgreSQL's text keys in byte order ("C"), as SQLite's BINARY collation has them.
struct Table {
  std::string_view name;
  std::string_view sqlite_order;
  std::string_view pg_order;
};
constexpr Table kTables[] = {
    {"models", "id", "id COLLATE \"C\""},
    {"jobs", "id", "id COLLATE \"C\""},
    {"poses", "model_id, idx", "model_id COLLATE \"C\", idx"},
    {"renders", "model_id, pose_index, kind",
     "model_id COLLATE \"C\", pose_index, kind COLLATE \"C\""},
    {"drop_runs", "id", "id COLLATE \"C\""},
    {"drop_counts", "drop_id, pose_index", "drop_id COLLATE \"C\", pose_index"},
    {"match_index", "model_id", "model_id COLLATE \"C\""},
    {"cameras", "id", "id COLLATE \"C\""},
    {"camera_backgrounds", "camera_id", "camera_id COLLATE \"C\""},
    {"api_keys", "id", "id COLLATE \"C\""},
};

using SqliteStatement = std::unique_ptr<sqlite3_stmt, decltype(&sqlite3_finalize)>;

core::Result<SqliteStatement> Prepare(sqlite::Connection& db, const std::string& sql) {
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db.handle(), sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK) {
    return db.LastError(sql);
  }
  return SqliteStatement(stmt, &sqlite3_finalize);
}

std::string_view SqliteBytes(sqlite3_stmt* stmt, int column) {
  const void* bytes = sqlite3_column_type(stmt, column) == SQLITE_BLOB
                          ? sqlite3_column_blob(stmt, column)
                          : static_cast<const void*>(sqlite3_column_text(stmt, column));
  return {static_cast<const char*>(bytes),
          static_cast<std::size_t>(sqlite3_column_bytes(stmt, column))};
}

// The column names of `table` on SQLite, which PostgreSQL's migration 1 has too.
core::Result<std::string> ColumnList(sqlite::Connection& db, std::string_view table) {
  POSEDB_ASSIGN_OR_RETURN(SqliteStatement stmt,
                          Prepare(db, "SELECT * FROM " + std::string(table) + " LIMIT 0"));
  std::string columns;
  for (int c = 0; c < sqlite3_column_count(stmt.get()); ++c) {
    columns.append(c == 0 ? "" : ", ").append(sqlite3_column_name(stmt.get(), c));
  }
  return columns;
}

core::Result<std::int64_t> CopyTable(sqlite::Connection& from, pg::Connection& to,
                                     const Table& table, const std::string& columns) {
  POSEDB_ASSIGN_OR_RETURN(SqliteStatement stmt,
                          Prepare(from, "SELECT " + columns + " FROM " + std::string(table.name)));
  const int n = sqlite3_column_count(stmt.get());
  std::string insert = "INSERT INTO " + std::string(table.name) + " (" + columns + ") VALUES (";
  for (int c = 0; c < n; ++c) insert.append(c == 0 ? "$" : ", $").append(std::to_string(c + 1));
  insert += ")";
  std::int64_t rows = 0;
  int step = SQLITE_ROW;
  while ((step = sqlite3_step(stmt.get())) == SQLITE_ROW) {
    pg::Params params;
    for (int c = 0; c < n; ++c) {
      switch (sqlite3_column_type(stmt.get(), c)) {
        case SQLITE_INTEGER:
          params.Add(static_cast<std::int64_t>(sqlite3_column_int64(stmt.get(), c)));
          break;
        case SQLITE_FLOAT:
          params.Add(sqlite3_column_double(stmt.get(), c));
          break;
        case SQLITE_BLOB:
          params.AddBytes(SqliteBytes(stmt.get(), c));
          break;
        case SQLITE_NULL:
          params.AddNull();
          break;
        default:
          params.Add(SqliteBytes(stmt.get(), c));
          break;
      }
    }
    POSEDB_RETURN_IF_ERROR(to.Run("copy_" + std::string(table.name), insert, params).status());
    ++rows;
  }
  if (step != SQLITE_DONE) return from.LastError("reading " + std::string(table.name));
  return rows;
}

// A table's contents as hashed on both sides: per value a type tag, its length and its bytes
// (integers in decimal, reals as the shortest text that reads back the same).
class ContentHash {
 public:
  void Value(char tag, std::string_view bytes) {
    const std::string head = std::string(1, tag) + std::to_string(bytes.size()) + ":";
    sha_.Update(head);
    sha_.Update(bytes);
  }
  void Int(std::int64_t v) { Value('i', std::to_string(v)); }
  void Real(double v) {
    char text[64];
    const auto end = std::to_chars(text, text + sizeof text, v).ptr;
    Value('r', std::string_view(text, static_cast<std::size_t>(end - text)));
  }
  std::string Hex() {
    static constexpr char kHex[] = "0123456789abcdef";
    std::string hex;
    for (std::uint8_t byte : sha_.Digest())
      hex.append(1, kHex[byte >> 4]).append(1, kHex[byte & 15]);
    return hex;
  }

 private:
  core::Sha256 sha_;
};

// Reads `table` back from both sides in key order, the PostgreSQL rows through a cursor in
// batches, each value as the type SQLite stored it, and hashes both.
core::Result<TableCopy> Compare(sqlite::Connection& from, pg::Connection& to, const Table& table,
                                const std::string& columns) {
  const std::string name(table.name);
  POSEDB_ASSIGN_OR_RETURN(SqliteStatement stmt,
                          Prepare(from, "SELECT " + columns + " FROM " + name + " ORDER BY " +
                                            std::string(table.sqlite_order)));
  const int n = sqlite3_column_count(stmt.get());
  POSEDB_ASSIGN_OR_RETURN(pg::Transaction tx, pg::Transaction::Begin(to));
  POSEDB_RETURN_IF_ERROR(to.Execute("DECLARE copy_check BINARY CURSOR FOR SELECT " + columns +
                                    " FROM " + name + " ORDER BY " + std::string(table.pg_order)));
  ContentHash sqlite_hash, pg_hash;
  TableCopy copy{name, 0, ""};
  std::int64_t pg_rows = 0;
  bool sqlite_done = false;
  for (;;) {
    POSEDB_ASSIGN_OR_RETURN(pg::Rows batch,
                            to.Run("copy_fetch", "FETCH 64 FROM copy_check", pg::Params()));
    for (int r = 0; r < batch.size(); ++r, ++pg_rows) {
      const int step = sqlite_done ? SQLITE_DONE : sqlite3_step(stmt.get());
      if (step != SQLITE_ROW) {
        sqlite_done = true;
        continue;
      }
      ++copy.rows;
      for (int c = 0; c < n; ++c) {
        switch (sqlite3_column_type(stmt.get(), c)) {
          case SQLITE_INTEGER:
            sqlite_hash.Int(sqlite3_column_int64(stmt.get(), c));
            pg_hash.Int(batch.Int(r, c));
            break;
          case SQLITE_FLOAT:
            sqlite_hash.Real(sqlite3_column_double(stmt.get(), c));
            pg_hash.Real(batch.Double(r, c));
            break;
          case SQLITE_NULL:
            sqlite_hash.Value('n', "");
            pg_hash.Value(batch.IsNull(r, c) ? 'n' : 'v', "");
            break;
          default:
            sqlite_hash.Value('s', SqliteBytes(stmt.get(), c));
            pg_hash.Value('s', batch.Text(r, c));
            break;
        }
      }
    }
    if (batch.empty()) break;
  }
  while (!sqlite_done && sqlite3_step(stmt.get()) == SQLITE_ROW) ++copy.rows;
  POSEDB_RETURN_IF_ERROR(tx.Commit());
  copy.sha256 = sqlite_hash.Hex();
  if (copy.rows != pg_rows || copy.sha256 != pg_hash.Hex()) {
    return core::DataLossError(
        "copy_mismatch", "table " + name + " differs after the copy: " + std::to_string(copy.rows) +
                             " rows in SQLite, " + std::to_string(pg_rows) + " in PostgreSQL" +
                             (copy.rows == pg_rows ? ", contents differ" : ""));
  }
  return copy;
}

// Refuses a target with rows, or empties it when told to.
core::Status PrepareTarget(pg::Connection& to, const std::string& pg_url, bool replace) {
  std::int64_t rows = 0;
  for (const Table& table : kTables) {
    POSEDB_ASSIGN_OR_RETURN(
        pg::Rows count, to.Run("count_" + std::string(table.name),
                               "SELECT COUNT(*) FROM " + std::string(table.name), pg::Params()));
    rows += count.Int(0, 0);
  }
  if (rows == 0) return core::OkStatus();
  if (!replace) {
    return core::FailedPreconditionError(
        "target_not_empty", pg::RedactedUrl(pg_url) + " holds " + std::to_string(rows) +
                                " rows already; migrate into an empty database, or pass "
                                "--replace to delete them first");
  }
  for (auto table = std::rbegin(kTables); table != std::rend(kTables); ++table) {
    POSEDB_RETURN_IF_ERROR(to.Execute("DELETE FROM " + std::string(table->name)));
  }
  return core::OkStatus();
}

}  // namespace

core::Result<std::vector<TableCopy>> CopySqliteToPostgres(const std::string& sqlite_path,
                                                          const std::string& pg_url,
                                                          const CopyOptions& options) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(sqlite_path, error)) {
    return core::NotFoundError("no_database", "no SQLite database at " + sqlite_path);
  }
  // Both schemas at their latest version, as a server opening them would leave them.
  POSEDB_RETURN_IF_ERROR(OpenSqliteStore(sqlite_path).status());
  POSEDB_RETURN_IF_ERROR(OpenPostgresStore(pg_url).status());
  POSEDB_ASSIGN_OR_RETURN(auto from, sqlite::Connection::Open(sqlite_path, 5000));
  POSEDB_ASSIGN_OR_RETURN(auto to, pg::Connection::Open(pg_url, ""));
  // One read snapshot of the file for the copy and the comparison.
  POSEDB_RETURN_IF_ERROR(from->Execute("BEGIN"));
  std::vector<std::string> columns;
  {
    POSEDB_ASSIGN_OR_RETURN(pg::Transaction tx, pg::Transaction::Begin(*to));
    POSEDB_RETURN_IF_ERROR(PrepareTarget(*to, pg_url, options.replace));
    for (const Table& table : kTables) {
      POSEDB_ASSIGN_OR_RETURN(columns.emplace_back(), ColumnList(*from, table.name));
      POSEDB_RETURN_IF_ERROR(CopyTable(*from, *to, table, columns.back()).status());
    }
    POSEDB_RETURN_IF_ERROR(tx.Commit());
  }
  std::vector<TableCopy> copies;
  for (std::size_t i = 0; i < std::size(kTables); ++i) {
    POSEDB_ASSIGN_OR_RETURN(copies.emplace_back(), Compare(*from, *to, kTables[i], columns[i]));
  }
  POSEDB_RETURN_IF_ERROR(from->Execute("COMMIT"));
  return copies;
}

}  // namespace posedb::storage
