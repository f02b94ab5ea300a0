#include "server/cli_poses.h"

#include "server/cli_common.h"

namespace posedb::server {

int RunPosesCommand(const std::vector<std::string>& args) {
  (void)args;
  return UsageError("poses: not built yet");
}

}  // namespace posedb::server
