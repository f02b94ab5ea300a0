// Placeholder until the render work lands.
#include "server/cli_render.h"

#include "server/cli_common.h"

namespace posedb::server {

int RunRenderCommand(const std::vector<std::string>& args) {
  (void)args;
  return UsageError("render: not built yet");
}

}  // namespace posedb::server
