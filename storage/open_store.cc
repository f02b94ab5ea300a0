#include "storage/open_store.h"

#include "storage/pg_db.h"
#include "storage/pg_store.h"
#include "storage/sqlite_store.h"

namespace posedb::storage {

bool IsPostgresUrl(const std::string& database) {
  return database.starts_with("postgresql://") || database.starts_with("postgres://");
}

core::Result<std::unique_ptr<Store>> OpenStore(const std::string& database) {
  if (IsPostgresUrl(database)) return OpenPostgresStore(database);
  return OpenSqliteStore(database);
}

std::string DisplayName(const std::string& database) {
  return IsPostgresUrl(database) ? pg::RedactedUrl(database) : database;
}

}  // namespace posedb::storage
