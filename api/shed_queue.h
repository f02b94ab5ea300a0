#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "api/httplib_include.h"

// cpp-httplib serves each connection on one thread of its task queue. Its ThreadPool queues
// connections without bound: under overload every new connection waits behind all the others,
// and answers (even refusals) arrive later and later. This queue hands a connection that finds
// every worker busy and `max_waiting` connections already waiting to a small pool of shedding
// threads instead, where ShedThisConnection() is true: the server answers its request at once
// with 503 and Retry-After and closes it, so overload costs clients a fast refusal, never an
// ever-growing wait, and the server recovers the moment the load drops.
namespace posedb::api {

class SheddingTaskQueue : public httplib::TaskQueue {
 public:
  // A shedder is held by a refused client for as long as that client takes to send its request
  // line and headers (up to the keep-alive timeout for a silent one), so there are several.
  SheddingTaskQueue(std::size_t workers, std::size_t max_waiting, std::size_t shedders = 8);
  ~SheddingTaskQueue() override;

  void enqueue(std::function<void()> fn) override;
  void shutdown() override;

 private:
  void Work(std::deque<std::function<void()>>* queue, std::condition_variable* ready,
            bool shedding);

  const std::size_t max_waiting_;
  std::mutex mu_;
  std::condition_variable work_ready_;
  std::condition_variable shed_ready_;
  std::deque<std::function<void()>> work_;
  std::deque<std::function<void()>> shed_;
  std::size_t idle_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

// True on a thread that serves a connection the queue refused. Thread-safe.
bool ShedThisConnection();

}  // namespace posedb::api
