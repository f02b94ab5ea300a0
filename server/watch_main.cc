// posedb-watch: `posedb watch`, the camera client of a cell PC (server/cli_watch.h).
//
// A binary of its own because it links OpenCV's videoio, whose backends (FFmpeg, GStreamer,
// libdc1394, ...) bring about 240 shared libraries and 0.45 s of loading to every start;
// posedb and posedb-full hand `watch` to it with the same arguments.

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "server/cli_watch.h"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (!args.empty() && (args[0] == "version" || args[0] == "--version")) {
    std::printf("posedb %s\n", POSEDB_VERSION);
    return 0;
  }
  // Run as `posedb watch ...` (through the launcher) or directly as `posedb-watch ...`.
  if (!args.empty() && args[0] == "watch") args.erase(args.begin());
  return posedb::server::RunWatchCommand(args);
}
