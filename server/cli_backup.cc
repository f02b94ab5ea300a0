#include "server/cli_backup.h"

#include <cstdio>

#include "server/cli_common.h"
#include "storage/sqlite_backup.h"

namespace posedb::server {

int RunBackupCommand(const std::vector<std::string>& raw_args) {
  const std::vector<OptionSpec> specs = {
      {"db", true, "the database to copy (default ./posedb.sqlite)"},
      {"help", false, "show this help"},
  };
  const auto args = ParsedArgs::Parse(raw_args, specs);
  if (!args.ok()) return UsageError(args.status().message());
  if (args->Has("help")) {
    std::printf(
        "usage: posedb backup [--db FILE] OUT\n\nCopies the database to OUT with SQLite's online "
        "backup API, consistent while a server runs, and checks the copy's integrity. Restore: "
        "stop the server, replace the database file with the copy (and remove its -wal and -shm "
        "files), start the server.\n\noptions:\n%s",
        OptionsHelp(specs).c_str());
    return 0;
  }
  if (args->positional().size() != 1) return UsageError("backup needs exactly one OUT file");
  const std::string db = args->Get("db").value_or("posedb.sqlite");
  const std::string out = args->positional()[0];
  const core::Status status = storage::BackupDatabase(db, out);
  if (!status.ok()) return Failure(status);
  std::printf("backed up %s to %s (integrity ok)\n", db.c_str(), out.c_str());
  return 0;
}

}  // namespace posedb::server
