#include "storage/records.h"

#include <array>
#include <string>
#include <string_view>

#include "core/random.h"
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
