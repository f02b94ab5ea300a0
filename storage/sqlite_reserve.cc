#include "storage/sqlite_reserve.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <utility>

#include "core/logging.h"

namespace posedb::storage::sqlite {
namespace {

// Free bytes on the file system holding `path`, as an unprivileged writer sees them; -1 when
// unknown.
std::int64_t FreeBytes(const std::string& path) {
  struct statvfs fs {};
  if (::statvfs(path.c_str(), &fs) != 0) return -1;
  return static_cast<std::int64_t>(fs.f_bavail) * static_cast<std::int64_t>(fs.f_frsize);
}

std::string Directory(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// Bytes the file at `path` really occupies (a sparse file occupies less than its size).
std::int64_t AllocatedBytes(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 0;
  return static_cast<std::int64_t>(st.st_blocks) * 512;
}

}  // namespace

DiskReserve::DiskReserve(std::string database_path, std::int64_t bytes)
    : path_(std::move(database_path) + "-reserve"), bytes_(bytes) {
  if (bytes_ <= 0) return;
  core::MutexLock lock(mu_);
  // A reserve left by an earlier run counts only when it is whole.
  held_ = AllocatedBytes(path_) >= bytes_;
}

void DiskReserve::RestoreIfRoom() {
  if (bytes_ <= 0) return;
  core::MutexLock lock(mu_);
  if (held_) return;
  const std::int64_t free = FreeBytes(Directory(path_));
  if (free >= 0 && free < 2 * bytes_) return;
  held_ = Create();
}

bool DiskReserve::Release() {
  core::MutexLock lock(mu_);
  if (!held_) return false;
  held_ = false;
  if (::unlink(path_.c_str()) != 0) {
    POSEDB_LOG(Warning) << "cannot remove the disk reserve " << path_;
    return false;
  }
  POSEDB_LOG(Warning) << "disk full: released the " << bytes_ / 1024 << " KiB reserve " << path_
                      << " to delete";
  return true;
}

bool DiskReserve::Held() {
  core::MutexLock lock(mu_);
  return held_;
}

bool DiskReserve::Create() {
  const int fd = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0) return false;
  // posix_fallocate allocates the blocks (a sparse file would free nothing when removed).
  const bool made = ::posix_fallocate(fd, 0, bytes_) == 0 && ::fsync(fd) == 0;
  ::close(fd);
  if (!made) ::unlink(path_.c_str());
  return made;
}

}  // namespace posedb::storage::sqlite
