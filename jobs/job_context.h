#pragma once

#include <atomic>
#include <functional>
#include <string>

#include "core/result.h"
#include "storage/store.h"

// What a job handler sees of the queue: its lease, progress reporting with cancellation, and
// the fenced writes that end it.
namespace posedb::jobs {

// Milliseconds since the epoch; injectable so tests control time.
using Clock = std::function<storage::TimestampMs()>;
storage::TimestampMs WallClockMs();

class JobContext {
 public:
  JobContext(storage::Store& store, storage::Lease lease, Clock clock,
             storage::TimestampMs lease_ms)
      : store_(store), lease_(std::move(lease)), clock_(std::move(clock)), lease_ms_(lease_ms) {}
  JobContext(const JobContext&) = delete;
  JobContext& operator=(const JobContext&) = delete;

  const storage::JobRecord& job() const { return lease_.job; }
  const storage::Lease& lease() const { return lease_; }
  storage::Store& store() { return store_; }
  storage::TimestampMs Now() const { return clock_(); }

  // Records progress (0..1) and renews the lease. kCancelled when the job was canceled (the
  // handler stops and returns it), kAborted "lease_lost" when another attempt owns the job now
  // and kAborted "interrupted" when the pool is draining. Cheap to call often: writes at most
  // every 200 ms unless `force`.
  core::Status Progress(double fraction, bool force = false);

  // Set by the worker pool's heartbeat when it learns of a cancel request or a lost lease, and
  // by a draining pool (the job stops with kAborted "interrupted" and goes back to the queue).
  void MarkCanceled() { canceled_.store(true); }
  void MarkLost() { lost_.store(true); }
  void MarkInterrupted() { interrupted_.store(true); }
  bool Canceled() const { return canceled_.load(); }
  bool Interrupted() const { return interrupted_.load(); }

  // Fenced completions (see storage::Store).
  core::Status CompletePoses(const storage::PosesJobResults& results);
  core::Status CompleteDrops(const storage::DropJobResults& results);

  // Latest progress reported, for the heartbeat.
  double last_progress() const { return last_progress_.load(); }

 private:
  storage::Store& store_;
  const storage::Lease lease_;
  const Clock clock_;
  const storage::TimestampMs lease_ms_;
  std::atomic<bool> canceled_{false};
  std::atomic<bool> lost_{false};
  std::atomic<bool> interrupted_{false};
  std::atomic<double> last_progress_{0.0};
  storage::TimestampMs last_write_ms_ = 0;
};

// One long step of a job (a parse, an analysis, the pictures) whose library polls a
// `cancelled` callback: the callback reports `fraction` through Progress, which renews the
// lease and learns of a cancel, a drain or a lost lease, so that a stop takes effect within
// one poll rather than at the end of the step. Finish then returns the job's own status
// (interrupted, canceled, lease_lost) in place of the library's kCancelled.
class StoppableStep {
 public:
  StoppableStep(JobContext& context, double fraction) : context_(context), fraction_(fraction) {}
  StoppableStep(const StoppableStep&) = delete;
  StoppableStep& operator=(const StoppableStep&) = delete;

  // Valid while this object lives; call it on one thread at a time.
  std::function<bool()> Cancelled() {
    return [this] {
      if (stop_.ok()) stop_ = context_.Progress(fraction_);
      return !stop_.ok();
    };
  }

  template <typename T>
  core::Result<T> Finish(core::Result<T> result) const {
    if (!stop_.ok()) return stop_;
    return result;
  }

 private:
  JobContext& context_;
  const double fraction_;
  core::Status stop_ = core::OkStatus();
};

}  // namespace posedb::jobs
