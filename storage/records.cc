#include "storage/records.h"

#include <algorithm>
#include <array>
#include <string>
#include <string_view>
#include <tuple>

#include "core/random.h"
#include "core/sha256.h"
#include "storage/store.h"

namespace posedb::storage {
namespace {

template <typename Enum, size_t N>
std::optional<Enum> FromName(const std::array<std::string_view, N>& names, std::string_view name) {
  for (size_t i = 0; i < N; ++i) {
    if (names[i] == name) return static_cast<Enum>(i);
  }
  return std::nullopt;
}

constexpr std::array<std::string_view, 4> kModelStatusNames = {"queued", "computing", "ready",
                                                               "failed"};
constexpr std::array<std::string_view, 2> kJobTypeNames = {"poses", "drops"};
constexpr std::array<std::string_view, 5> kJobStateNames = {"queued", "running", "succeeded",
                                                            "failed", "canceled"};

}  // namespace

std::string MatchIndexSourceSha256(const std::vector<RenderRecord>& renders) {
  // The order and the bytes are those the server hashed before the jobs stored indexes (the
  // rows of ListRenders, ORDER BY pose_index, kind), so that indexes persisted then stay
  // current.
  std::vector<const RenderRecord*> sources;
  for (const RenderRecord& r : renders) {
    if (r.pose_index >= 0 &&
        (r.kind == "mask" || r.kind == "shaded" || r.kind == "height" || r.kind == "bottom")) {
      sources.push_back(&r);
    }
  }
  std::sort(sources.begin(), sources.end(), [](const RenderRecord* a, const RenderRecord* b) {
    return std::tie(a->pose_index, a->kind) < std::tie(b->pose_index, b->kind);
  });
  std::string hashes;
  for (const RenderRecord* r : sources)
    hashes += std::to_string(r->pose_index) + r->kind + r->sha256;
  return core::Sha256Hex(hashes);
}

std::string_view ModelStatusName(ModelStatus status) {
  return kModelStatusNames[static_cast<size_t>(status)];
}
std::optional<ModelStatus> ModelStatusFromName(std::string_view name) {
  return FromName<ModelStatus>(kModelStatusNames, name);
}
std::string_view JobTypeName(JobType type) { return kJobTypeNames[static_cast<size_t>(type)]; }
std::optional<JobType> JobTypeFromName(std::string_view name) {
  return FromName<JobType>(kJobTypeNames, name);
}
std::string_view JobStateName(JobState state) { return kJobStateNames[static_cast<size_t>(state)]; }
std::optional<JobState> JobStateFromName(std::string_view name) {
  return FromName<JobState>(kJobStateNames, name);
}

std::string NewId(std::string_view prefix) {
  // From the kernel's CSPRNG: ids are unguessable, not just unique.
  return std::string(prefix) + '_' + core::RandomHex(8);
}

}  // namespace posedb::storage
