#pragma once

#include <string>
#include <string_view>

// The two binaries of posedb (see launcher_main.cc): `posedb`, small and quick to start, runs
// `poses` and the sandboxed mesh parser; `posedb-full`, beside it, runs everything else.
namespace posedb::server {

inline constexpr std::string_view kLauncherBinaryName = "posedb";
inline constexpr std::string_view kFullBinaryName = "posedb-full";

// The path of `name` in the folder of the running binary (symbolic links resolved, so a link
// to posedb in /usr/local/bin still finds its sibling).
std::string SiblingBinary(std::string_view name);

// What the server runs as its mesh parser: the small launcher beside it, which starts in a
// quarter of the time; this binary itself when there is none (both serve `__parse-mesh`).
std::string ParseHelperBinary();

}  // namespace posedb::server
