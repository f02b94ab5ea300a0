#pragma once

#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "core/mutex.h"
#include "core/result.h"

// Connections for concurrent callers, for either backend (storage/sqlite_store.cc,
// storage/pg_store.cc): each is used by one thread at a time, at most max_connections are
// open, and a caller waits for one to come back when all are taken.
namespace posedb::storage {

template <class Connection>
class ConnectionPool {
 public:
  using Opener = std::function<core::Result<std::unique_ptr<Connection>>()>;
  // Whether a returned connection may serve again (one that broke, or was left inside a
  // transaction, is closed instead). None: every one may.
  using Reusable = std::function<bool(const Connection&)>;

  ConnectionPool(int max_connections, Opener open, Reusable reusable = nullptr)
      : max_connections_(max_connections), open_(std::move(open)), reusable_(std::move(reusable)) {}

  class Handle {
   public:
    Handle(ConnectionPool* pool, std::unique_ptr<Connection> db)
        : pool_(pool), db_(std::move(db)) {}
    Handle(Handle&&) = default;
    ~Handle() {
      if (db_) pool_->Return(std::move(db_));
    }
    Connection& operator*() { return *db_; }
    Connection* operator->() { return db_.get(); }

   private:
    ConnectionPool* pool_;
    std::unique_ptr<Connection> db_;
  };

  core::Result<Handle> Acquire() EXCLUDES(mu_) {
    core::MutexLock lock(mu_);
    cv_.Wait(mu_, [&]() REQUIRES(mu_) { return !idle_.empty() || opened_ < max_connections_; });
    if (!idle_.empty()) {
      std::unique_ptr<Connection> db = std::move(idle_.back());
      idle_.pop_back();
      return Handle(this, std::move(db));
    }
    ++opened_;
    // Opening is file or network I/O: not under the lock.
    lock.Unlock();
    auto db = open_();
    if (!db.ok()) {
      lock.Lock();
      --opened_;
      cv_.NotifyOne();
      return db.status();
    }
    return Handle(this, std::move(*db));
  }

 private:
  void Return(std::unique_ptr<Connection> db) EXCLUDES(mu_) {
    const bool reusable = !reusable_ || reusable_(*db);
    if (!reusable) db.reset();
    core::MutexLock lock(mu_);
    if (reusable) {
      idle_.push_back(std::move(db));
    } else {
      --opened_;
    }
    cv_.NotifyOne();
  }

  const int max_connections_;
  const Opener open_;
  const Reusable reusable_;
  core::Mutex mu_;
  core::CondVar cv_;
  std::vector<std::unique_ptr<Connection>> idle_ GUARDED_BY(mu_);
  int opened_ GUARDED_BY(mu_) = 0;
};

}  // namespace posedb::storage
