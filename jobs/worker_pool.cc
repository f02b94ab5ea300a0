#include "jobs/worker_pool.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>

#include <nlohmann/json.hpp>

#include "core/logging.h"
#include "core/stopwatch.h"

namespace posedb::jobs {
namespace {

std::string ErrorJson(const core::Status& status) {
  // Titles for people; the detail is the status message, which never carries exception text
  // from third-party code (docs/STYLE.md rule 14 stops those at the adapters).
  std::string title;
  switch (status.code()) {
    case core::StatusCode::kInvalidArgument:
    case core::StatusCode::kInvalidContent:
    case core::StatusCode::kUnsupportedFormat:
      title = "Invalid input";
      break;
    case core::StatusCode::kFailedPrecondition:
      title = "Cannot compute";
      break;
    case core::StatusCode::kResourceExhausted:
      title = "Too large";
      break;
    case core::StatusCode::kDiskFull:
      title = "Disk full";
      break;
    case core::StatusCode::kDeadlineExceeded:
      title = "Took too long";
      break;
    case core::StatusCode::kParserFailed:
      title = "Parser failed";
      break;
    default:
      title = "Internal error";
      break;
  }
  const nlohmann::ordered_json error = {
      {"title", title}, {"detail", status.message()}, {"reason", status.reason()}};
  // Bytes that are not UTF-8 (a parser may quote the file) become U+FFFD, so that the stored
  // text always parses.
  return error.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

// Sets every thread of this process that runs at a niceness above `nice` back to it (where
// the process may raise priority; otherwise nothing changes).
void RestoreThreadPriorities(int nice) {
  std::error_code error;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task", error)) {
    const auto thread = static_cast<id_t>(std::strtol(task.path().filename().c_str(), nullptr, 10));
    errno = 0;
    const int now = ::getpriority(PRIO_PROCESS, thread);
    if (errno == 0 && now > nice) ::setpriority(PRIO_PROCESS, thread, nice);
  }
}

}  // namespace

bool Retryable(const core::Status& status, int failures_before) {
  // No default: a new code does not compile until it is decided here.
  switch (status.code()) {
    // The parser failed on this input: most likely for good, but a loaded machine may have
    // had a part, so once more.
    case core::StatusCode::kParserFailed:
      return failures_before == 0;
    // The server's state, not the job's: the next attempt may find it better (a full disk
    // with room again among them).
    case core::StatusCode::kUnavailable:
    case core::StatusCode::kInternal:
    case core::StatusCode::kDeadlineExceeded:
    case core::StatusCode::kDataLoss:
    case core::StatusCode::kDiskFull:
    case core::StatusCode::kRateLimited:
    case core::StatusCode::kAborted:
      return true;
    // The job's own input or state: the same attempt fails the same way.
    case core::StatusCode::kOk:
    case core::StatusCode::kCancelled:
    case core::StatusCode::kInvalidArgument:
    case core::StatusCode::kInvalidContent:
    case core::StatusCode::kUnsupportedFormat:
    case core::StatusCode::kNotFound:
    case core::StatusCode::kAlreadyExists:
    case core::StatusCode::kFailedPrecondition:
    case core::StatusCode::kResourceExhausted:
    case core::StatusCode::kUnimplemented:
    case core::StatusCode::kUnauthenticated:
    case core::StatusCode::kPermissionDenied:
      return false;
  }
  return false;
}

storage::TimestampMs RetryDelayMs(int attempt) {
  return std::min<storage::TimestampMs>(60'000, 1000LL << std::clamp(attempt - 1, 0, 6));
}

WorkerPool::WorkerPool(storage::Store& store, std::map<storage::JobType, JobHandler> handlers,
                       WorkerPoolOptions options, JobObserver observer)
    : store_(store),
      handlers_(std::move(handlers)),
      options_(std::move(options)),
      observer_(std::move(observer)) {}

WorkerPool::~WorkerPool() { Drain(std::chrono::milliseconds(0)); }

core::Status WorkerPool::Start() {
  server_nice_ = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
  if (LeadsMaintenance()) {
    POSEDB_ASSIGN_OR_RETURN(const int requeued, store_.RequeueExpired(options_.clock()));
    if (requeued > 0) POSEDB_LOG(Info) << "requeued " << requeued << " jobs with expired leases";
  }
  if (options_.workers > 0 && options_.queue_notices) {
    auto followed = store_.FollowQueue([this] { Notice(); });
    if (followed.ok()) {
      queue_follower_ = std::move(*followed);
    } else if (followed.status().code() != core::StatusCode::kUnimplemented) {
      POSEDB_LOG(Warning) << "no queue notices, the workers poll: " << followed.status();
    }
  }
  {
    core::MutexLock lock(mu_);
    started_ = true;
  }
  for (int i = 0; i < options_.workers; ++i) threads_.emplace_back([this, i] { WorkerLoop(i); });
  heartbeat_ = std::thread([this] { HeartbeatLoop(); });
  return core::OkStatus();
}

void WorkerPool::Wake() {
  core::MutexLock lock(mu_);
  ++notices_;
  wake_.NotifyOne();
}

void WorkerPool::Notice() {
  core::MutexLock lock(mu_);
  ++notices_;
  wake_.NotifyAll();
}

bool WorkerPool::LeadsMaintenance() {
  // Asked at every heartbeat: the leadership lapses after three heartbeats without one (a
  // frozen process), and no sooner than 10 s, so that a slow database write in the heartbeat
  // does not pass it around.
  const auto lapse =
      std::max<std::chrono::milliseconds>(3 * options_.heartbeat, std::chrono::seconds(10));
  const auto lead = store_.LeadMaintenance(lapse);
  if (!lead.ok()) POSEDB_LOG(Warning) << "asking for the maintenance leadership: " << lead.status();
  const bool leading = lead.ok() && *lead;
  if (leading != leading_) {
    POSEDB_LOG(Info) << (leading ? "took" : "lost")
                     << " the maintenance leadership of the database (the rescue of expired "
                        "leases)";
    leading_ = leading;
  }
  return leading;
}

void WorkerPool::StopClaiming() {
  core::MutexLock lock(mu_);
  stopping_ = true;
  wake_.NotifyAll();
}

void WorkerPool::Drain(std::chrono::milliseconds grace) {
  {
    core::MutexLock lock(mu_);
    if (!started_ || drained_) return;
    drained_ = true;
    stopping_ = true;
    wake_.NotifyAll();
    // Running jobs may finish within the grace period.
    wake_.WaitFor(mu_, grace, [&]() REQUIRES(mu_) { return active_.empty(); });
    for (auto& [id, context] : active_) context->MarkInterrupted();
    // The rest of the drain (the jobs' way to their next progress point, on their threads and
    // the renderers', and the teardown) and the exit run at the server's priority.
    if (options_.nice != 0) RestoreThreadPriorities(server_nice_.load());
  }
  wake_.NotifyAll();
  for (std::thread& t : threads_) t.join();
  heartbeat_.join();
  queue_follower_.reset();
  // Whatever was interrupted goes back to the queue for the next start.
  for (int i = 0; i < options_.workers; ++i) {
    const auto released =
        store_.ReleaseLeases(options_.instance_id + "/" + std::to_string(i), options_.clock());
    if (released.ok() && *released > 0) {
      POSEDB_LOG(Info) << "handed " << *released << " interrupted job(s) back to the queue";
    }
  }
}

void WorkerPool::WorkerLoop(int index) {
  const std::string owner = options_.instance_id + "/" + std::to_string(index);
  const auto thread = static_cast<id_t>(::gettid());
  if (options_.nice != 0) {
    const int nice = std::min(19, server_nice_.load() + options_.nice);
    if (::setpriority(PRIO_PROCESS, thread, nice) != 0) {
      POSEDB_LOG(Warning) << "worker " << index << " keeps the server's priority";
    }
  }
  // Leaving the loop (the pool stops), the thread takes the server's niceness back for its
  // teardown.
  struct LeaveLoop {
    id_t thread;
    int nice;
    ~LeaveLoop() {
      if (nice >= 0) ::setpriority(PRIO_PROCESS, thread, nice);
    }
  } leave{thread, options_.nice != 0 ? server_nice_.load() : -1};
  if (options_.on_worker_start) options_.on_worker_start();
  const std::chrono::milliseconds poll =
      queue_follower_ != nullptr ? options_.notified_poll : options_.idle_poll;
  for (;;) {
    std::uint64_t notices_seen = 0;
    {
      core::MutexLock lock(mu_);
      if (stopping_) return;
      notices_seen = notices_;
    }
    auto lease = store_.ClaimJob(owner, options_.clock(), options_.lease_ms);
    if (lease.ok() && lease->has_value()) {
      // A claim still in flight when the pool stopped claiming (SIGTERM; the claim may have
      // waited for the database's write lock) hands its job straight back: after the signal
      // no job starts.
      bool stopping = false;
      {
        core::MutexLock lock(mu_);
        stopping = stopping_;
      }
      if (stopping) {
        const auto released = store_.ReleaseLeases(owner, options_.clock());
        POSEDB_LOG(Info) << "job " << lease->value().job.id
                         << " was claimed as the pool stopped; returned to the queue unstarted"
                         << (released.ok() ? "" : ": " + released.status().ToString());
        return;
      }
      RunJob(lease->value());
      continue;
    }
    if (!lease.ok()) POSEDB_LOG(Warning) << "claiming a job failed: " << lease.status();
    core::MutexLock lock(mu_);
    if (stopping_) return;
    // A notice that came while this worker claimed sends it back to the queue at once.
    wake_.WaitFor(mu_, poll, [&]() REQUIRES(mu_) { return stopping_ || notices_ != notices_seen; });
  }
}

void WorkerPool::RunJob(const storage::Lease& lease) {
  // Shared with the heartbeat, which may still hold it for a renewal when the job has ended
  // (a renewal then finds the lease gone and changes nothing).
  const auto shared =
      std::make_shared<JobContext>(store_, lease, options_.clock, options_.lease_ms);
  JobContext& context = *shared;
  {
    core::MutexLock lock(mu_);
    active_[lease.job.id] = shared;
  }
  ++running_;
  core::Stopwatch watch;
  Emit(lease.job, "running", "attempt " + std::to_string(lease.attempt), 0);

  core::Status status;
  auto handler = handlers_.find(lease.job.type);
  if (handler == handlers_.end()) {
    status = core::InternalError("no_handler", "no handler for this job type");
  } else {
    try {
      status = handler->second(context);
    } catch (const std::exception&) {
      status = core::InternalError("exception", "the job handler threw an exception");
    }
  }
  const double seconds = watch.ElapsedMs() / 1000;
  const storage::TimestampMs now = options_.clock();
  if (status.ok()) {
    Emit(lease.job, "succeeded", "", seconds);
  } else if (status.code() == core::StatusCode::kAborted) {
    // Nothing to record: another attempt owns the job now, or this pool is draining and hands
    // the lease back to the queue when the drain completes.
    if (context.Interrupted()) {
      Emit(lease.job, "interrupted", "", seconds);
    } else {
      Emit(lease.job, "lost", status.message(), seconds);
    }
  } else if (status.code() == core::StatusCode::kCancelled) {
    const core::Status written = store_.AcknowledgeCancel(lease, now);
    Emit(lease.job, "canceled", written.ok() ? "" : written.ToString(), seconds);
  } else {
    const bool retry =
        Retryable(status, lease.job.failures) && lease.job.failures + 1 < lease.job.max_attempts;
    const core::Status written =
        store_.FailJob(lease, ErrorJson(status), retry, now + RetryDelayMs(lease.attempt), now);
    Emit(lease.job, retry ? "retry" : "failed", status.ToString(), seconds);
    if (!written.ok()) POSEDB_LOG(Warning) << "recording the failure: " << written;
  }
  --running_;
  core::MutexLock lock(mu_);
  active_.erase(lease.job.id);
  wake_.NotifyAll();
}

void WorkerPool::HeartbeatLoop() {
  for (;;) {
    std::vector<std::shared_ptr<JobContext>> contexts;
    {
      core::MutexLock lock(mu_);
      wake_.WaitFor(mu_, options_.heartbeat,
                    [&]() REQUIRES(mu_) { return stopping_ && active_.empty(); });
      if (stopping_ && active_.empty()) return;
      contexts.reserve(active_.size());
      for (const auto& [id, context] : active_) contexts.push_back(context);
    }
    // The renewals are database writes, which may wait for a busy database: outside mu_, so
    // that workers and StopClaiming do not wait for them. A job that ends meanwhile keeps its
    // context alive here; its renewal is fenced by the store and changes nothing.
    for (const std::shared_ptr<JobContext>& context : contexts) {
      const auto status = store_.RenewLease(context->lease(), context->last_progress(),
                                            options_.clock(), options_.lease_ms);
      if (!status.ok()) continue;
      if (*status == storage::LeaseStatus::kCancelRequested) context->MarkCanceled();
      if (*status == storage::LeaseStatus::kLost) context->MarkLost();
    }
    contexts.clear();
    if (!LeadsMaintenance()) continue;
    const auto requeued = store_.RequeueExpired(options_.clock());
    if (requeued.ok() && *requeued > 0) {
      POSEDB_LOG(Info) << "requeued " << *requeued << " jobs with expired leases";
      Notice();
    }
  }
}

void WorkerPool::Emit(const storage::JobRecord& job, const std::string& transition,
                      const std::string& detail, double seconds) {
  POSEDB_LOG(Info) << "job " << job.id << " (" << storage::JobTypeName(job.type) << ", model "
                   << job.model_id << ") " << transition << (detail.empty() ? "" : ": ") << detail;
  if (observer_) observer_(JobEvent{&job, transition, detail, seconds});
}

}  // namespace posedb::jobs
