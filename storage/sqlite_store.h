#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/result.h"
#include "storage/store.h"

// The embedded SQLite implementation of Store: one file, WAL mode, busy timeout, foreign keys,
// numbered migrations by PRAGMA user_version, BEGIN IMMEDIATE for writes.
namespace posedb::storage {

struct SqliteOptions {
  int busy_timeout_ms = 5000;
  int max_connections = 8;  // readers run in parallel; SQLite serialises the writers
  // Room kept beside the database (`<path>-reserve`) for deletes on a full disk; 0: none.
  std::int64_t reserve_bytes = 1 << 20;
};

// The schema version this binary writes.
int LatestSchemaVersion();

// Opens or creates the database at `path` and migrates it to the latest schema.
// kFailedPrecondition "schema_too_new" when the file was written by a newer posedb.
core::Result<std::unique_ptr<Store>> OpenSqliteStore(const std::string& path,
                                                     const SqliteOptions& options = {});

}  // namespace posedb::storage
