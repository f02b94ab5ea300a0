#pragma once

#include <string>
#include <vector>

// `posedb drop MESH [--drops N] [--restitution R] [--friction F] [--height-mm H] [--seed S]
// [--json]`.
namespace posedb::server {

// Returns the process exit code.
int RunDropCommand(const std::vector<std::string>& args);

}  // namespace posedb::server
