#pragma once

#include <string>
#include <vector>

// `posedb render MESH --out DIR [--px-per-mm S | --size WxH] [pose options]`.
namespace posedb::server {

// Returns the process exit code.
int RunRenderCommand(const std::vector<std::string>& args);

}  // namespace posedb::server
