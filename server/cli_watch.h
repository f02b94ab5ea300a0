#pragma once

#include <string>
#include <vector>

// `posedb watch --server URL --camera ID --source DEVICE|FILE|DIR|URL [options]`: the camera
// client of a cell PC. It reads frames from a V4L2 device, a video file, a stream or a folder of
// images (vision/frame_source.h), sends each to POST /v1/match on one keep-alive connection and
// prints one JSON line per frame on stdout for the robot controller; frames/s and latency on
// stderr. It runs in posedb-watch, the one binary that links OpenCV's videoio (server/
// CMakeLists.txt); posedb and posedb-full hand the command to it.
namespace posedb::server {

// Returns the process exit code: 0 at the end of a file or folder, after --max-frames frames or
// on SIGINT/SIGTERM (each with a summary line on stderr); kExitFailure after one line on stderr
// for a source that cannot be read, a server that stays unreachable, an answer that no frame
// can change (400, 401, 403, 404) or too many failed frames in a row; kExitUsage for bad
// options. Installs handlers for SIGINT and SIGTERM and ignores SIGPIPE.
int RunWatchCommand(const std::vector<std::string>& args);

}  // namespace posedb::server
