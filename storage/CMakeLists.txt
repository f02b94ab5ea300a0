# Storage knows nothing of HTTP; SQLite lives only here (docs/STYLE.md rule 3).
posedb_library(NAME storage
  SRCS records.cc change_events.cc schema.cc sqlite_db.cc sqlite_store.cc sqlite_backup.cc
  DEPS posedb::core
  PRIVATE_DEPS SQLite::SQLite3 nlohmann_json::nlohmann_json)
