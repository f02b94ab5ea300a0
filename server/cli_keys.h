#pragma once

#include <string>
#include <vector>

// `posedb keys add|list|revoke --db FILE ...`: API keys for a server's database.
namespace posedb::server {

// Returns the process exit code.
int RunKeysCommand(const std::vector<std::string>& args);

}  // namespace posedb::server
