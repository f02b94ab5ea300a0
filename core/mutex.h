#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>

#include "core/thread_annotations.h"

// A std::mutex that clang's thread-safety analysis knows (core/thread_annotations.h), its scoped
// lock, and a condition variable that waits on it. Members it guards are declared
// `GUARDED_BY(mu_)`; the clang build checks every access (docs/STYLE.md rule 16).
namespace posedb::core {

// Thread-safe. Not recursive. Also a BasicLockable (lock/unlock), so std::condition_variable_any
// can wait on it, but prefer MutexLock and CondVar, which the analysis follows.
class CAPABILITY("mutex") Mutex {
 public:
  Mutex() = default;
  Mutex(const Mutex&) = delete;
  Mutex& operator=(const Mutex&) = delete;

  void Lock() ACQUIRE() { mu_.lock(); }
  void Unlock() RELEASE() { mu_.unlock(); }
  bool TryLock() TRY_ACQUIRE(true) { return mu_.try_lock(); }

  // BasicLockable / Lockable spellings.
  void lock() ACQUIRE() { mu_.lock(); }
  void unlock() RELEASE() { mu_.unlock(); }
  bool try_lock() TRY_ACQUIRE(true) { return mu_.try_lock(); }

 private:
  friend class CondVar;
  std::mutex mu_;
};

// Holds a Mutex for its scope. Unlock() and Lock() release and take it again in between (the
// destructor releases it only when held).
class SCOPED_CAPABILITY MutexLock {
 public:
  explicit MutexLock(Mutex& mu) ACQUIRE(mu) : mu_(mu) { mu_.Lock(); }
  ~MutexLock() RELEASE() {
    if (locked_) mu_.Unlock();
  }
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

  void Unlock() RELEASE() {
    mu_.Unlock();
    locked_ = false;
  }
  void Lock() ACQUIRE() {
    mu_.Lock();
    locked_ = true;
  }

 private:
  Mutex& mu_;
  bool locked_ = true;
};

// std::condition_variable over a core::Mutex, which the caller holds (REQUIRES): each wait
// releases it while blocked and holds it again when it returns. A predicate reads guarded
// state, so declare the lambda `[&]() REQUIRES(mu_) { ... }`. Thread-safe.
class CondVar {
 public:
  CondVar() = default;
  CondVar(const CondVar&) = delete;
  CondVar& operator=(const CondVar&) = delete;

  void NotifyOne() { cv_.notify_one(); }
  void NotifyAll() { cv_.notify_all(); }

  void Wait(Mutex& mu) REQUIRES(mu) {
    Adopted held(mu);
    cv_.wait(held.lock);
  }
  template <typename Predicate>
  void Wait(Mutex& mu, Predicate ready) REQUIRES(mu) {
    Adopted held(mu);
    cv_.wait(held.lock, std::move(ready));
  }
  // False when `timeout` passed without a notification (wakeups may be spurious).
  template <typename Rep, typename Period>
  bool WaitFor(Mutex& mu, std::chrono::duration<Rep, Period> timeout) REQUIRES(mu) {
    Adopted held(mu);
    return cv_.wait_for(held.lock, timeout) == std::cv_status::no_timeout;
  }
  // ready() at the end: false when `timeout` passed and it still is not.
  template <typename Rep, typename Period, typename Predicate>
  bool WaitFor(Mutex& mu, std::chrono::duration<Rep, Period> timeout, Predicate ready)
      REQUIRES(mu) {
    Adopted held(mu);
    return cv_.wait_for(held.lock, timeout, std::move(ready));
  }

 private:
  // The caller's lock seen as a std::unique_lock for the duration of one wait; it stays the
  // caller's when the wait ends, also by an exception from a predicate.
  struct Adopted {
    explicit Adopted(Mutex& mu) : lock(mu.mu_, std::adopt_lock) {}
    ~Adopted() { lock.release(); }
    std::unique_lock<std::mutex> lock;
  };

  std::condition_variable cv_;
};

}  // namespace posedb::core
