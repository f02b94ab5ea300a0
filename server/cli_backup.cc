#include "server/cli_backup.h"

#include <cstdio>

#include "server/cli_common.h"
#include "storage/open_store.h"
#include "storage/sqlite_backup.h"

namespace posedb::server {

int RunBackupCommand(const std::vector<std::string>& raw_args) {
  const std::vector<OptionSpec> specs = {
      {"db", true, kDatabaseHelp},
      {"help", false, "show this help"},
  };
  const auto args = ParsedArgs::Parse(raw_args, specs);
  if (!args.ok()) return UsageError(args.status().message());
  if (args->Has("help")) {
    std::printf(
        "usage: posedb backup [--db FILE] OUT\n\nCopies the database to OUT with SQLite's online "
        "backup API, consistent while a server runs, and checks the copy's integrity. Restore: "
        "stop the server, replace the database file with the copy (and remove its -wal and -shm "
        "files), start the server. A PostgreSQL database is backed up with PostgreSQL's own tools: "
        "pg_dump --format=custom (restore with pg_restore), or base backups and WAL archiving."
        "\n\noptions:\n%s",
        OptionsHelp(specs).c_str());
    return 0;
  }
  if (args->positional().size() != 1) return UsageError("backup needs exactly one OUT file");
  const std::string db = DatabaseFrom(*args);
  const std::string out = args->positional()[0];
  if (storage::IsPostgresUrl(db)) {
    return Failure(
        core::UnimplementedError("backup_postgresql",
                                 "posedb backup copies SQLite files; back up a PostgreSQL database "
                                 "with pg_dump --format=custom --dbname=\"" +
                                     storage::DisplayName(db) + "\" (restore with pg_restore)"));
  }
  const core::Status status = storage::BackupDatabase(db, out);
  if (!status.ok()) return Failure(status);
  std::printf("backed up %s to %s (integrity ok)\n", db.c_str(), out.c_str());
  return 0;
}

}  // namespace posedb::server
