#include "server/launcher.h"

#include <unistd.h>

#include <filesystem>
#include <system_error>

namespace posedb::server {

std::string SiblingBinary(std::string_view name) {
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return std::string(name);  // execv then reports what is missing
  return (self.parent_path() / name).string();
}

std::string ParseHelperBinary() {
  const std::string launcher = SiblingBinary(kLauncherBinaryName);
  if (::access(launcher.c_str(), X_OK) == 0) return launcher;
  return "/proc/self/exe";
}

}  // namespace posedb::server
