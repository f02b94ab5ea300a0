#pragma once

#include <string>
#include <vector>

// `posedb match --db FILE --camera ID IMAGE [--model ID[,ID...]] [--json]`: matches one frame
// offline against a database's cameras and pose indexes.
namespace posedb::server {

// Returns the process exit code.
int RunMatchCommand(const std::vector<std::string>& args);

}  // namespace posedb::server
