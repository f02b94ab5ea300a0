#pragma once

#include <string_view>
#include <vector>

// Numbered schema migrations of the PostgreSQL store (docs/STYLE.md rule 18), as storage/schema.h
// has SQLite's: never edited once landed; a change is a new entry. Migration i takes the
// version in table schema_version from i to i + 1. Internal to storage/.
namespace posedb::storage {

const std::vector<std::string_view>& PgMigrations();

}  // namespace posedb::storage
