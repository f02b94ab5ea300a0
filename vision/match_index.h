#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/mutex.h"
#include "core/thread_annotations.h"
#include "vision/pose_index.h"

// The in-memory pose index of every model a server can match, read by many requests at once
// while models come and go (RCU style: readers hold an immutable snapshot; writers publish a
// new one).
namespace posedb::vision {

// An immutable set of model indexes. Shared read-only by the requests that hold it.
struct IndexSnapshot {
  std::map<std::string, std::shared_ptr<const ModelIndex>> models;
  std::uint64_t version = 0;  // increases with every change
};

// Thread-safe: Snapshot() never waits for a build (writers build outside the lock and only
// swap a pointer under it).
class MatchIndex {
 public:
  MatchIndex();
  MatchIndex(const MatchIndex&) = delete;
  MatchIndex& operator=(const MatchIndex&) = delete;

  // The current snapshot; valid (unchanged) for as long as the caller holds it.
  std::shared_ptr<const IndexSnapshot> Snapshot() const EXCLUDES(mu_);
  // Adds or replaces one model's index.
  void Put(std::shared_ptr<const ModelIndex> model) EXCLUDES(writer_mu_, mu_);
  // Removes a model; false when it was not there.
  bool Remove(const std::string& model_id) EXCLUDES(writer_mu_, mu_);
  // Removes every model not in `keep`; returns how many went.
  int RetainOnly(const std::set<std::string>& keep) EXCLUDES(writer_mu_, mu_);

 private:
  void Publish(std::map<std::string, std::shared_ptr<const ModelIndex>> models) REQUIRES(writer_mu_)
      EXCLUDES(mu_);

  core::Mutex writer_mu_;   // serialises writers (copy, change, publish); taken before mu_
  mutable core::Mutex mu_;  // guards current_ (the pointer swap only)
  std::shared_ptr<const IndexSnapshot> current_ GUARDED_BY(mu_);
};

}  // namespace posedb::vision
