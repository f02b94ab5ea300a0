#pragma once

#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "api/httplib_include.h"
#include "core/mutex.h"
#include "core/thread_annotations.h"

// cpp-httplib serves each connection on one thread of its task queue. Its ThreadPool queues
// connections without bound: under overload every new connection waits behind all the others,
// and answers (even refusals) arrive later and later. This queue hands a connection that finds
// every worker busy and `max_waiting` connections already waiting to a small pool of shedding
// threads instead, where ShedThisConnection() is true: the server answers its request at once
// with 503 and Retry-After and closes it, so overload costs clients a fast refusal, never an
// ever-growing wait, and the server recovers the moment the load drops.
namespace posedb::api {

// Raised while connections wait for a worker: its fd is readable then, and idle keep-alive
// connections, which watch it, close (connection.h), so that waiting ones get their threads.
// Thread-safe.
class Crowding {
 public:
  Crowding();
  ~Crowding();
  Crowding(const Crowding&) = delete;
  Crowding& operator=(const Crowding&) = delete;

  int fd() const { return fd_; }
  void Set(bool crowded) EXCLUDES(mu_);

 private:
  const int fd_;  // an eventfd: readable while crowded
  core::Mutex mu_;
  bool crowded_ GUARDED_BY(mu_) = false;
};

class SheddingTaskQueue : public httplib::TaskQueue {
 public:
  // A shedder is held by a refused client for as long as that client takes to send its request
  // line and headers (at most the head deadline, connection.h), so there are several.
  // `crowding` (may be null) is raised while a connection waits for a worker.
  SheddingTaskQueue(std::size_t workers, std::size_t max_waiting, std::size_t shedders = 8,
                    std::shared_ptr<Crowding> crowding = nullptr);
  ~SheddingTaskQueue() override;

  void enqueue(std::function<void()> fn) override EXCLUDES(mu_);
  void shutdown() override EXCLUDES(mu_);

 private:
  // A worker's loop (shedding: a shedder's, on shed_).
  void Work(bool shedding) EXCLUDES(mu_);

  const std::size_t max_waiting_;
  const std::shared_ptr<Crowding> crowding_;
  core::Mutex mu_;
  core::CondVar work_ready_;
  core::CondVar shed_ready_;
  std::deque<std::function<void()>> work_ GUARDED_BY(mu_);
  std::deque<std::function<void()>> shed_ GUARDED_BY(mu_);
  std::size_t idle_ GUARDED_BY(mu_) = 0;
  bool stopping_ GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;  // started by the constructor, joined by shutdown
};

// True on a thread that serves a connection the queue refused. Thread-safe.
bool ShedThisConnection();

}  // namespace posedb::api
