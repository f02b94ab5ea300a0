#include "api/shed_queue.h"

#include <sys/eventfd.h>
#include <unistd.h>

#include <cstdint>
#include <utility>

namespace posedb::api {
namespace {

thread_local bool t_shedding = false;

}  // namespace

Crowding::Crowding() : fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}

Crowding::~Crowding() {
  if (fd_ >= 0) ::close(fd_);
}

void Crowding::Set(bool crowded) {
  core::MutexLock lock(mu_);
  if (crowded == crowded_ || fd_ < 0) return;
  crowded_ = crowded;
  // Level-triggered: the counter stays non-zero (readable) until cleared.
  std::uint64_t value = 1;
  const ssize_t n =
      crowded ? ::write(fd_, &value, sizeof value) : ::read(fd_, &value, sizeof value);
  (void)n;
}

SheddingTaskQueue::SheddingTaskQueue(std::size_t workers, std::size_t max_waiting,
                                     std::size_t shedders, std::shared_ptr<Crowding> crowding)
    : max_waiting_(max_waiting), crowding_(std::move(crowding)) {
  for (std::size_t i = 0; i < workers; ++i) {
    threads_.emplace_back([this] { Work(false); });
  }
  for (std::size_t i = 0; i < shedders; ++i) {
    threads_.emplace_back([this] { Work(true); });
  }
}

SheddingTaskQueue::~SheddingTaskQueue() { shutdown(); }

void SheddingTaskQueue::enqueue(std::function<void()> fn) {
  bool shed = false;
  {
    core::MutexLock lock(mu_);
    // idle_ counts workers waiting for a task; queued tasks will take some of them.
    const std::size_t free_workers = idle_ > work_.size() ? idle_ - work_.size() : 0;
    shed = free_workers == 0 && work_.size() >= max_waiting_;
    (shed ? shed_ : work_).push_back(std::move(fn));
    // An eventfd write, cheap enough under the lock, which keeps Set calls in order.
    if (crowding_ && free_workers == 0) crowding_->Set(true);
  }
  (shed ? shed_ready_ : work_ready_).NotifyOne();
}

void SheddingTaskQueue::shutdown() {
  {
    core::MutexLock lock(mu_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
  }
  work_ready_.NotifyAll();
  shed_ready_.NotifyAll();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

void SheddingTaskQueue::Work(bool shedding) {
  t_shedding = shedding;
  core::CondVar& ready = shedding ? shed_ready_ : work_ready_;
  for (;;) {
    std::function<void()> fn;
    {
      core::MutexLock lock(mu_);
      std::deque<std::function<void()>>& queue = shedding ? shed_ : work_;
      if (!shedding) ++idle_;
      ready.Wait(mu_, [&]() REQUIRES(mu_) { return !queue.empty() || stopping_; });
      if (!shedding) --idle_;
      if (queue.empty()) return;  // stopping, nothing left
      fn = std::move(queue.front());
      queue.pop_front();
      if (crowding_ && !shedding && work_.empty()) crowding_->Set(false);
    }
    fn();
  }
}

bool ShedThisConnection() { return t_shedding; }

}  // namespace posedb::api
