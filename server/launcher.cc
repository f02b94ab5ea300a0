#include "server/launcher.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <vector>

namespace posedb::server {

std::string SiblingBinary(std::string_view name) {
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return std::string(name);  // execv then reports what is missing
  return (self.parent_path() / name).string();
}

int ExecSibling(std::string_view name, int argc, char** argv) {
  const std::string binary = SiblingBinary(name);
  std::vector<char*> args(argv, argv + argc);
  args[0] = const_cast<char*>(binary.c_str());
  args.push_back(nullptr);
  ::execv(binary.c_str(), args.data());
  std::fprintf(stderr, "posedb: cannot start %s: %s\n", binary.c_str(), std::strerror(errno));
  return 127;
}

std::string ParseHelperBinary() {
  const std::string launcher = SiblingBinary(kLauncherBinaryName);
  if (::access(launcher.c_str(), X_OK) == 0) return launcher;
  return "/proc/self/exe";
}

}  // namespace posedb::server
