#pragma once

#include <cstdint>
#include <string>

#include "core/mutex.h"
#include "core/thread_annotations.h"

// Room set aside beside a SQLite database so that deletes work on a full disk: SQLite in WAL
// mode writes before it frees anything, so a disk filled by uploads and renders could not be
// emptied by deleting models. The reserve is a preallocated file (`<database>-reserve`); a
// delete that finds the disk full releases it and tries again, and it is made again once the
// disk has room (docs/RELIABILITY.md). Internal to storage/. Thread-safe.
namespace posedb::storage::sqlite {

class DiskReserve {
 public:
  // `bytes` 0: no reserve.
  DiskReserve(std::string database_path, std::int64_t bytes);

  // Makes the file when it is missing and the disk has room for twice its size (so that
  // making it never fills the disk). Cheap when the reserve is in place.
  void RestoreIfRoom() EXCLUDES(mu_);
  // Frees the reserve's space; false when there was none to free.
  bool Release() EXCLUDES(mu_);
  bool Held() EXCLUDES(mu_);

 private:
  bool Create() REQUIRES(mu_);

  const std::string path_;
  const std::int64_t bytes_;
  core::Mutex mu_;
  bool held_ GUARDED_BY(mu_) = false;
};

}  // namespace posedb::storage::sqlite
