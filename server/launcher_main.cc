// posedb: the command people and scripts run.
//
// `posedb poses` and the sandboxed mesh parser (`posedb __parse-mesh`, which the server starts
// for every upload) run in this binary, which links only the geometry stack (assimp, CGAL,
// GMP): it starts in about 3 ms. posedb-full links all the server's shared libraries (OpenCV,
// Bullet, SQLite, OpenSSL, cpp-httplib: 41 in all, most of them bound at load time), and the
// dynamic loader alone takes it 10 ms more to start; measured in bench/RESULTS.md. Every other
// command replaces this process with posedb-full from the same folder, with the same
// arguments: the same pid, signals, stdio and exit code as if it had been run directly.
// `watch`, the camera client, goes to posedb-watch, the one binary that links OpenCV's videoio
// (FFmpeg, GStreamer: about 240 more shared libraries, which posedb-full does not load).

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "jobs/mesh_parse_sandbox.h"
#include "server/cli_poses.h"
#include "server/launcher.h"

int main(int argc, char** argv) {
  const std::string_view command = argc > 1 ? argv[1] : "";
  if (command == posedb::jobs::kParseMeshSubcommand) return posedb::jobs::RunMeshParseChild();
  if (command == "poses") {
    return posedb::server::RunPosesCommand(std::vector<std::string>(argv + 2, argv + argc));
  }
  if (command == "version" || command == "--version") {
    std::printf("posedb %s\n", POSEDB_VERSION);
    return 0;
  }
  if (command == "watch") {
    return posedb::server::ExecSibling(posedb::server::kWatchBinaryName, argc, argv);
  }
  return posedb::server::ExecSibling(posedb::server::kFullBinaryName, argc, argv);
}
