#pragma once

#include <string>
#include <vector>

// `posedb poses MESH [--unit mm] [--json] [pose options]`.
namespace posedb::server {

// Returns the process exit code.
int RunPosesCommand(const std::vector<std::string>& args);

}  // namespace posedb::server
