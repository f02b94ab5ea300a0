#include "storage/records.h"

#include <array>
#include <random>
#include <string_view>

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
  // random_device reads the kernel's entropy pool: ids are unguessable, not just unique.
  thread_local std::random_device device;
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id(prefix);
  id += '_';
  for (int i = 0; i < 4; ++i) {
    std::uint32_t word = device();
    for (int k = 0; k < 4; ++k) {
      id += kHex[word & 0xf];
      word >>= 4;
    }
  }
  return id;
}

}  // namespace posedb::storage
