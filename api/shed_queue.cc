#include "api/shed_queue.h"

#include <utility>

namespace posedb::api {
namespace {

thread_local bool t_shedding = false;

}  // namespace

SheddingTaskQueue::SheddingTaskQueue(std::size_t workers, std::size_t max_waiting,
                                     std::size_t shedders)
    : max_waiting_(max_waiting) {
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
    }
    fn();
  }
}

bool ShedThisConnection() { return t_shedding; }

}  // namespace posedb::api
