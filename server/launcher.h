#pragma once

#include <string>
#include <string_view>

// The binaries of posedb (see launcher_main.cc): `posedb`, small and quick to start, runs
// `poses` and the sandboxed mesh parser; `posedb-watch`, beside it, the camera client (the only
// one that loads OpenCV's videoio); `posedb-full` everything else.
namespace posedb::server {

inline constexpr std::string_view kLauncherBinaryName = "posedb";
inline constexpr std::string_view kFullBinaryName = "posedb-full";
inline constexpr std::string_view kWatchBinaryName = "posedb-watch";

// The path of `name` in the folder of the running binary (symbolic links resolved, so a link
// to posedb in /usr/local/bin still finds its sibling).
std::string SiblingBinary(std::string_view name);

// Replaces this process with the sibling binary `name`, with the same arguments (argv[0] set
// to its path): the same pid, signals, stdio and exit code. Returns only when it cannot start,
// with exit code 127 after one line on stderr naming the missing binary.
int ExecSibling(std::string_view name, int argc, char** argv);

// What the server runs as its mesh parser: the small launcher beside it, which starts in a
// quarter of the time; this binary itself when there is none (both serve `__parse-mesh`).
std::string ParseHelperBinary();

}  // namespace posedb::server
