#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

// What posedb keeps: plain records, one per table row (docs/DESIGN.md section 6). Storage knows
// neither HTTP nor geometry: structured parts travel as JSON text, matrices as numbers.
namespace posedb::storage {

// Milliseconds since the Unix epoch, UTC.
using TimestampMs = std::int64_t;

enum class ModelStatus { kQueued, kComputing, kReady, kFailed };
std::string_view ModelStatusName(ModelStatus status);
std::optional<ModelStatus> ModelStatusFromName(std::string_view name);

struct ModelRecord {
  std::string id;
  std::string name;
  ModelStatus status = ModelStatus::kQueued;
  std::string format;        // "stl", "obj", ... as given or detected
  std::string unit;          // "mm", "cm", "m", "in"
  std::string options_json;  // pose options the model was computed with
  std::string sha256;        // of the original upload, hex
  std::int64_t size_bytes = 0;
  TimestampMs created_ms = 0;
  TimestampMs updated_ms = 0;
  // Filled when the poses job succeeds: the analysis without its poses (mesh report, hull,
  // mass, equilibria, warnings), as the API shows it.
  std::string summary_json;
  int pose_count = 0;
  std::string error_json;    // {"title", "detail"} when failed
  std::string owner_key_id;  // the API key that uploaded it ("" without authentication)
};

struct PoseRecord {
  std::string model_id;
  int index = 0;
  double probability = 0;  // the landing estimate, or quasi-static (the model's options say)
  double probability_quasi_static = 0;
  double probability_ci95_lo = 0;
  double probability_ci95_hi = 0;
  double normal[3] = {0, 0, 0};
  double transform[16] = {};  // row-major 4x4
  double com_height_mm = 0;
  double tilt_deg = 0;
  double support_area_mm2 = 0;
  int symmetry_class = 0;
  int family_size = 1;
  std::string json;  // the whole pose as the CLI prints it
};

// A PNG with the scale it was drawn at. pose_index -1 for model-wide pictures.
struct RenderRecord {
  std::string model_id;
  int pose_index = -1;
  std::string kind;  // "shaded", "mask", "height", "overview", "contact-sheet", "landing"
  std::string png;
  std::string sha256;
  int width = 0;
  int height = 0;
  double px_per_mm = 0;
  double origin_u = 0;
  double origin_v = 0;
};

// A model's serialized match index (vision/pose_index.h) and what it was built from.
struct MatchIndexRecord {
  std::string model_id;
  int format_version = 0;
  std::string source_sha256;  // MatchIndexSourceSha256 of the renders it was built from
  std::string features;       // the serialized index
  TimestampMs created_ms = 0;
};

// What a match index is built from, as a hash: the SHA-256 (hex) of every pose render of kind
// "mask", "shaded" or "height" (pose_index >= 0), each as its pose index, kind and sha256, in
// the order of (pose_index, kind). An index whose source_sha256 differs was built from other
// renders and is rebuilt. The poses job and the match service both use it, so that an index
// the job stores is current for the server. Takes the records in any order. Thread-safe.
std::string MatchIndexSourceSha256(const std::vector<RenderRecord>& renders);

enum class JobType { kPoses, kDrops };
std::string_view JobTypeName(JobType type);
std::optional<JobType> JobTypeFromName(std::string_view name);

enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCanceled };
std::string_view JobStateName(JobState state);
std::optional<JobState> JobStateFromName(std::string_view name);
inline bool IsFinal(JobState state) {
  return state == JobState::kSucceeded || state == JobState::kFailed ||
         state == JobState::kCanceled;
}

// Claims beyond max_attempts that a job may use up by losing its lease (its server died).
inline constexpr int kMaxLostLeases = 20;

struct JobRecord {
  std::string id;
  JobType type = JobType::kPoses;
  std::string model_id;
  JobState state = JobState::kQueued;
  double progress = 0;
  int attempts = 0;      // claims so far; the fence of every state change
  int failures = 0;      // attempts that ended in an error (not a lost lease)
  int max_attempts = 3;  // failures allowed; lost leases get kMaxLostLeases more claims
  std::string lease_owner;
  TimestampMs lease_expires_ms = 0;
  TimestampMs not_before_ms = 0;  // retry back-off
  bool cancel_requested = false;
  std::string params_json;
  std::string result_json;
  std::string error_json;  // {"title", "detail"}
  TimestampMs created_ms = 0;
  TimestampMs started_ms = 0;
  TimestampMs finished_ms = 0;
};

struct DropCountRecord {
  int pose_index = 0;
  int count = 0;
  double frequency = 0;
  double ci_low = 0;
  double ci_high = 0;
  double probability = 0;
};

struct DropRunRecord {
  std::string id;
  std::string model_id;
  std::string job_id;
  int drops = 0;
  int type_i = 0;
  int type_ii = 0;
  double tv_distance = 0;
  double seconds = 0;
  std::string params_json;
  std::string result_json;  // the full result document
  std::vector<DropCountRecord> counts;
  TimestampMs created_ms = 0;
};

struct CameraRecord {
  std::string id;
  std::string name;
  std::string calibration_json;
  TimestampMs created_ms = 0;
  TimestampMs updated_ms = 0;
};

// An API key; the key itself is shown once when made and never stored, only its SHA-256.
struct ApiKeyRecord {
  std::string id;
  std::string name;
  std::string role;  // "admin", "engineer", "camera"
  std::string key_sha256;
  std::string prefix;  // the key's first characters, to recognise it in lists
  TimestampMs created_ms = 0;
  TimestampMs revoked_ms = 0;  // 0 while valid
};

// Everything a finished poses job writes, in one transaction.
struct PosesJobResults {
  std::string summary_json;
  std::vector<PoseRecord> poses;
  std::vector<RenderRecord> renders;
  std::string job_result_json;
  // The match index built from `renders` (replacing the model's stored one); without it the
  // stored one is removed, and the match service builds it from the renders when first needed.
  std::optional<MatchIndexRecord> match_index;
};

// Everything a finished drop job writes, in one transaction.
struct DropJobResults {
  DropRunRecord run;
  std::vector<RenderRecord> renders;
  std::string job_result_json;
};

}  // namespace posedb::storage
