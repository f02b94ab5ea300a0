#pragma once

#include <memory>
#include <string>

#include "core/result.h"
#include "storage/store.h"

// One way in to whichever store a database argument names (docs/DESIGN.md section 6):
// "postgresql://..." or "postgres://..." is a PostgreSQL database (storage/pg_store.h), any
// other text the path of a SQLite file (storage/sqlite_store.h), the default.
namespace posedb::storage {

// True for a PostgreSQL URL.
bool IsPostgresUrl(const std::string& database);

// Opens and migrates the store `database` names.
core::Result<std::unique_ptr<Store>> OpenStore(const std::string& database);

// `database` as it may be shown in messages and logs: a URL's password replaced by "***".
std::string DisplayName(const std::string& database);

}  // namespace posedb::storage
