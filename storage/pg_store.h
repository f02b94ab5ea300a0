#pragma once

#include <memory>
#include <string>

#include "core/result.h"
#include "storage/store.h"

// The PostgreSQL implementation of Store (docs/DESIGN.md section 6): any number of posedb
// processes on any hosts share one database. libpq with results in binary format, a pool of
// connections, numbered migrations in table schema_version, row locks for the job queue's
// claim (FOR UPDATE SKIP LOCKED) and fence (FOR UPDATE on the job row).
namespace posedb::storage {

struct PgOptions {
  int max_connections = 8;
  // A schema to keep the tables in, created when missing (tests give each their own); empty:
  // the connection's search path, "public" unless the URL says otherwise.
  std::string schema;
};

// The schema version this binary writes on PostgreSQL.
int PgLatestSchemaVersion();

// Connects to `url` (postgresql://user@host/db, or any libpq connection string) and migrates
// its schema. kUnavailable "busy" when the server cannot be reached; kFailedPrecondition
// "schema_too_new" when a newer posedb wrote it.
core::Result<std::unique_ptr<Store>> OpenPostgresStore(const std::string& url,
                                                       const PgOptions& options = {});

// Drops `schema` with everything in it (tests clean up with it).
core::Status DropPostgresSchema(const std::string& url, const std::string& schema);

}  // namespace posedb::storage
