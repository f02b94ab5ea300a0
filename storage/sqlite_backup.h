#pragma once

#include <string>

#include "core/status.h"

// Online backups of a posedb SQLite database.
namespace posedb::storage {

// Copies the database at `db_path` to `out_path` with SQLite's online backup API: consistent
// while a server writes to it (WAL readers do not block), in steps so writers are not stalled.
// `out_path` must not exist (kAlreadyExists). The copy is checked with PRAGMA integrity_check
// (kDataLoss "corrupt" when it fails). Thread-safe.
core::Status BackupDatabase(const std::string& db_path, const std::string& out_path);

// PRAGMA integrity_check of the database at `path`: ok, or kDataLoss with its first complaint.
core::Status CheckIntegrity(const std::string& path);

}  // namespace posedb::storage
