// Placeholder until the drop work lands.
#include "server/cli_drop.h"

#include "server/cli_common.h"

namespace posedb::server {

int RunDropCommand(const std::vector<std::string>& args) {
  (void)args;
  return UsageError("drop: not built yet");
}

}  // namespace posedb::server
