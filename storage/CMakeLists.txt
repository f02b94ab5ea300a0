# Storage knows nothing of HTTP; SQLite and libpq live only here (docs/STYLE.md rule 3).
posedb_library(NAME storage
  SRCS records.cc change_events.cc schema.cc sqlite_db.cc sqlite_reserve.cc sqlite_store.cc sqlite_backup.cc
       pg_db.cc pg_schema.cc pg_store.cc open_store.cc sqlite_to_pg.cc
  DEPS posedb::core
  PRIVATE_DEPS SQLite::SQLite3 PkgConfig::LIBPQ nlohmann_json::nlohmann_json)
