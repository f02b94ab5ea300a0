#include "api/shed_queue.h"

#include <atomic>
#include <utility>

namespace posedb::api {
namespace {

thread_local bool t_shedding = false;
std::atomic<std::size_t> g_shed_count{0};

}  // namespace

SheddingTaskQueue::SheddingTaskQueue(std::size_t workers, std::size_t max_waiting,
                                     std::size_t shedders)
    : max_waiting_(max_waiting) {
  for (std::size_t i = 0; i < workers; ++i) threads_.emplace_back([this] { Work(&work_, false); });
  for (std::size_t i = 0; i < shedders; ++i) threads_.emplace_back([this] { Work(&shed_, true); });
}

SheddingTaskQueue::~SheddingTaskQueue() { shutdown(); }

void SheddingTaskQueue::enqueue(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    // idle_ counts workers waiting for a task; queued tasks will take some of them.
    const std::size_t free_workers = idle_ > work_.size() ? idle_ - work_.size() : 0;
    if (free_workers > 0 || work_.size() < max_waiting_) {
      work_.push_back(std::move(fn));
    } else {
      shed_.push_back(std::move(fn));
      ++g_shed_count;
    }
  }
  wake_.notify_all();
}

void SheddingTaskQueue::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

void SheddingTaskQueue::Work(std::deque<std::function<void()>>* queue, bool shedding) {
  t_shedding = shedding;
  for (;;) {
    std::function<void()> fn;
    {
      std::unique_lock<std::mutex> lock(mu_);
      if (!shedding) ++idle_;
      wake_.wait(lock, [&] { return !queue->empty() || stopping_; });
      if (!shedding) --idle_;
      if (queue->empty()) return;  // stopping, nothing left
      fn = std::move(queue->front());
      queue->pop_front();
    }
    fn();
  }
}

std::size_t SheddingTaskQueue::ShedCount() { return g_shed_count.load(); }

bool ShedThisConnection() { return t_shedding; }

}  // namespace posedb::api
