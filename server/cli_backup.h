#pragma once

#include <string>
#include <vector>

// `posedb backup --db FILE OUT`: a consistent copy of a database, also while a server runs.
namespace posedb::server {

// Returns the process exit code.
int RunBackupCommand(const std::vector<std::string>& args);

}  // namespace posedb::server
