#include "storage/change_events.h"

#include <utility>

namespace posedb::storage {

ChangeEvents::Subscription::~Subscription() {
  if (events_ != nullptr) events_->Unsubscribe(id_);
}

ChangeEvents::Subscription ChangeEvents::Subscribe(Listener listener) {
  core::MutexLock lock(mu_);
  const int id = next_id_++;
  listeners_.emplace(id, std::move(listener));
  return Subscription(this, id);
}

void ChangeEvents::Unsubscribe(int id) {
  core::MutexLock lock(mu_);
  listeners_.erase(id);
}

void ChangeEvents::Publish(const Change& change) {
  core::MutexLock lock(mu_);
  for (const auto& [id, listener] : listeners_) listener(change);
}

}  // namespace posedb::storage
