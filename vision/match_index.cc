#include "vision/match_index.h"

namespace posedb::vision {

MatchIndex::MatchIndex() : current_(std::make_shared<IndexSnapshot>()) {}

std::shared_ptr<const IndexSnapshot> MatchIndex::Snapshot() const {
  core::MutexLock lock(mu_);
  return current_;
}

void MatchIndex::Publish(std::map<std::string, std::shared_ptr<const ModelIndex>> models) {
  auto next = std::make_shared<IndexSnapshot>();
  next->models = std::move(models);
  core::MutexLock lock(mu_);
  next->version = current_->version + 1;
  current_ = std::move(next);
}

void MatchIndex::Put(std::shared_ptr<const ModelIndex> model) {
  core::MutexLock writer(writer_mu_);
  auto models = Snapshot()->models;
  models[model->model_id] = std::move(model);
  Publish(std::move(models));
}

bool MatchIndex::Remove(const std::string& model_id) {
  core::MutexLock writer(writer_mu_);
  auto models = Snapshot()->models;
  if (models.erase(model_id) == 0) return false;
  Publish(std::move(models));
  return true;
}

int MatchIndex::RetainOnly(const std::set<std::string>& keep) {
  core::MutexLock writer(writer_mu_);
  auto models = Snapshot()->models;
  int removed = 0;
  for (auto it = models.begin(); it != models.end();) {
    if (keep.count(it->first) == 0) {
      it = models.erase(it);
      ++removed;
    } else {
      ++it;
    }
  }
  if (removed > 0) Publish(std::move(models));
  return removed;
}

}  // namespace posedb::vision
