#include "jobs/job_context.h"

#include <chrono>

namespace posedb::jobs {

storage::TimestampMs WallClockMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

core::Status JobContext::Progress(double fraction, bool force) {
  last_progress_.store(fraction);
  if (lost_.load()) {
    return core::AbortedError("lease_lost", "another attempt owns this job now");
  }
  if (interrupted_.load()) {
    return core::AbortedError("interrupted", "the server is shutting down");
  }
  if (canceled_.load()) return core::CancelledError("canceled", "the job was canceled");
  const storage::TimestampMs now = clock_();
  if (!force && now - last_write_ms_ < 200) return core::OkStatus();
  last_write_ms_ = now;
  POSEDB_ASSIGN_OR_RETURN(const storage::LeaseStatus status,
                          store_.RenewLease(lease_, fraction, now, lease_ms_));
  switch (status) {
    case storage::LeaseStatus::kHeld:
      return core::OkStatus();
    case storage::LeaseStatus::kCancelRequested:
      canceled_.store(true);
      return core::CancelledError("canceled", "the job was canceled");
    case storage::LeaseStatus::kLost:
      lost_.store(true);
      return core::AbortedError("lease_lost", "another attempt owns this job now");
  }
  return core::OkStatus();
}

core::Status JobContext::CompletePoses(const storage::PosesJobResults& results) {
  if (canceled_.load()) return core::CancelledError("canceled", "the job was canceled");
  return store_.CompletePosesJob(lease_, results, clock_());
}

core::Status JobContext::CompleteDrops(const storage::DropJobResults& results) {
  if (canceled_.load()) return core::CancelledError("canceled", "the job was canceled");
  return store_.CompleteDropJob(lease_, results, clock_());
}

}  // namespace posedb::jobs
