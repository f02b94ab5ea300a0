#pragma once

#include <string>
#include <vector>

// `posedb serve [--db FILE] [--port N] [--bind ADDR] [--workers N]`: the HTTP API and the job
// workers on one database.
namespace posedb::server {

// Returns the process exit code: 0 after a clean shutdown on SIGTERM or SIGINT.
int RunServeCommand(const std::vector<std::string>& args);

// `posedb worker [--db URL] [--workers N]`: the job workers alone, no HTTP; exit code as serve.
int RunWorkerCommand(const std::vector<std::string>& args);

}  // namespace posedb::server
