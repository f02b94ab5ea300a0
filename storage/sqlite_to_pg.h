#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"

// Moving a SQLite database to PostgreSQL (`posedb migrate`, docs/DESIGN.md section 6): every
// row of every table, copied as it is (ids, states, timestamps, blobs), in one PostgreSQL
// transaction from one SQLite read snapshot (a server may keep running on the file), then read
// back from both in key order and compared by a SHA-256 of each table's contents.
namespace posedb::storage {

struct CopyOptions {
  // Delete whatever the target holds first; without it a target with rows is refused.
  bool replace = false;
};

// One table as copied: its rows, and the SHA-256 of its contents, the same on both sides.
struct TableCopy {
  std::string table;
  std::int64_t rows = 0;
  std::string sha256;
};

// Copies `sqlite_path` (migrated to the latest schema first, as a server would) into `pg_url`
// (its schema created or migrated). Errors: kNotFound "no_database" when the file does not
// exist; kFailedPrecondition "target_not_empty"; kDataLoss "copy_mismatch" when the read-back
// differs, "blob_hash_mismatch" when a blob's bytes do not hash to its key (nothing is left
// half-copied: the copy committed only if it was whole, and a mismatch names its table); the
// stores' own errors otherwise.
core::Result<std::vector<TableCopy>> CopySqliteToPostgres(const std::string& sqlite_path,
                                                          const std::string& pg_url,
                                                          const CopyOptions& options = {});

}  // namespace posedb::storage
