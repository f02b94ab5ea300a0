#pragma once

#include <functional>
#include <map>
#include <string>

#include "core/mutex.h"
#include "core/thread_annotations.h"

// In-process notifications of the store changes this process makes (docs/DESIGN.md section 5,
// "The front door"): whoever changes a camera or a model in the store (the API's routes, the
// server's job observer) publishes it here after the write, and the caches of that data (the
// match service's cameras and pose indexes, matching/match_service.h) reload it at once instead
// of waiting for their poll. Changes other processes make to the same SQLite file are not
// seen here; on PostgreSQL, `posedb serve` publishes here what Store::FollowChanges hears of
// other processes' changes. The caches keep a slow poll for what neither reaches.
namespace posedb::storage {

enum class ChangeKind {
  kCamera,  // created, recalibrated, its background set or removed, deleted
  kModel,   // its poses job finished (succeeded, failed, canceled), or deleted
};

struct Change {
  ChangeKind kind = ChangeKind::kModel;
  std::string id;  // camera_id or model_id
};

// Thread-safe. Listeners run on the publishing thread, one publication at a time.
class ChangeEvents {
 public:
  using Listener = std::function<void(const Change&)>;

  ChangeEvents() = default;
  ChangeEvents(const ChangeEvents&) = delete;
  ChangeEvents& operator=(const ChangeEvents&) = delete;

  // A listener's registration; its destruction unsubscribes, after which the listener is not
  // running and is never called again. Must not be destroyed by a listener.
  class Subscription {
   public:
    Subscription() = default;
    Subscription(ChangeEvents* events, int id) : events_(events), id_(id) {}
    Subscription(Subscription&& other) noexcept : events_(other.events_), id_(other.id_) {
      other.events_ = nullptr;
    }
    Subscription& operator=(Subscription&&) = delete;
    ~Subscription();

   private:
    ChangeEvents* events_ = nullptr;
    int id_ = 0;
  };

  // Calls `listener` for every change published from now on, until the subscription ends.
  // The events must outlive the subscription.
  [[nodiscard]] Subscription Subscribe(Listener listener) EXCLUDES(mu_);

  // Calls every listener with `change`, on this thread, and returns when they all have. Call
  // it after the change is in the store. A listener must not publish, subscribe or unsubscribe.
  void Publish(const Change& change) EXCLUDES(mu_);
  void CameraChanged(const std::string& camera_id) { Publish({ChangeKind::kCamera, camera_id}); }
  void ModelChanged(const std::string& model_id) { Publish({ChangeKind::kModel, model_id}); }

 private:
  void Unsubscribe(int id) EXCLUDES(mu_);

  // Held while listeners run (they read the store: this lock is held across I/O on purpose,
  // docs/STYLE.md rule 16), so that an unsubscribed listener is never running and changes
  // reach each listener in the order they were published.
  core::Mutex mu_;
  std::map<int, Listener> listeners_ GUARDED_BY(mu_);
  int next_id_ GUARDED_BY(mu_) = 1;
};

}  // namespace posedb::storage
