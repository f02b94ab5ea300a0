#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/result.h"
#include "storage/change_events.h"
#include "storage/records.h"

// The persistence interface of posedb (docs/DESIGN.md section 6). SQLite implements it today
// (storage/sqlite_store.h); a PostgreSQL backend can follow without anything above storage
// changing. Every method is thread-safe and atomic. Errors: kNotFound for unknown ids,
// kDiskFull "disk_full", kUnavailable "busy", kDataLoss "corrupt", kInternal.
namespace posedb::storage {

struct NewModel {
  ModelRecord model;     // id, name, format, unit, options_json, sha256, size_bytes
  std::string original;  // the upload, byte for byte
  JobRecord job;         // the poses job to queue with it
};

struct CreatedModel {
  ModelRecord model;
  JobRecord job;
  bool created = false;  // false: the same bytes with the same options existed already
};

struct Page {
  int limit = 50;
  int offset = 0;
};

// A claimed job: the record and the attempt whose fence every later write must carry.
struct Lease {
  JobRecord job;
  std::string owner;
  int attempt = 0;
};

// The outcome of a lease renewal.
enum class LeaseStatus { kHeld, kLost, kCancelRequested };

struct QueueCounts {
  int queued = 0;
  int running = 0;
  int succeeded = 0;
  int failed = 0;
  int canceled = 0;
};

// A camera's background frame (the empty table), as the encoded image it was uploaded as.
struct CameraBackgroundRecord {
  std::string camera_id;
  std::string image;
  int width = 0;
  int height = 0;
  std::string sha256;
  TimestampMs updated_ms = 0;
};

// The changes other processes make to a shared database, as they commit; its destruction
// stops the listening (Store::FollowChanges).
class ChangeFollower {
 public:
  virtual ~ChangeFollower() = default;
};

class Store {
 public:
  virtual ~Store() = default;

  // Models.
  // Stores the upload and queues its job, or returns the model that has the same sha256 and
  // options already (with its latest job).
  virtual core::Result<CreatedModel> CreateModel(const NewModel& model) = 0;
  virtual core::Result<ModelRecord> GetModel(const std::string& id) = 0;
  virtual core::Result<std::vector<ModelRecord>> ListModels(const Page& page) = 0;
  virtual core::Result<int> CountModels() = 0;
  // Removes the model and everything derived from it; its unfinished jobs are canceled.
  virtual core::Status DeleteModel(const std::string& id) = 0;
  virtual core::Result<std::string> GetOriginal(const std::string& model_id) = 0;

  // Blobs: uploads, PNGs and match indexes, each stored once under the SHA-256 (hex) of its
  // bytes, which is what models, renders and indexes refer to them by (ModelRecord::sha256,
  // RenderRecord::sha256). kNotFound "blob_not_found" for a hash nothing refers to.
  virtual core::Result<std::string> GetBlob(const std::string& sha256) = 0;

  // Poses and pictures.
  virtual core::Result<std::vector<PoseRecord>> ListPoses(const std::string& model_id) = 0;
  virtual core::Result<PoseRecord> GetPose(const std::string& model_id, int index) = 0;
  virtual core::Result<RenderRecord> GetRender(const std::string& model_id, int pose_index,
                                               const std::string& kind) = 0;
  // Every render of a model without its PNG bytes: kinds, sizes, scales, hashes.
  virtual core::Result<std::vector<RenderRecord>> ListRenders(const std::string& model_id) = 0;

  // Jobs: queued -> running -> succeeded | failed | canceled (docs/DESIGN.md section 7).
  virtual core::Result<JobRecord> EnqueueJob(const JobRecord& job) = 0;
  virtual core::Result<JobRecord> GetJob(const std::string& id) = 0;
  virtual core::Result<std::vector<JobRecord>> ListJobs(const Page& page,
                                                        const std::string& model_id) = 0;
  virtual core::Result<QueueCounts> CountJobs() = 0;
  // Claims the oldest runnable queued job for `owner` in one statement, or nullopt.
  virtual core::Result<std::optional<Lease>> ClaimJob(const std::string& owner, TimestampMs now_ms,
                                                      TimestampMs lease_ms) = 0;
  // Extends the lease and records progress; only the holder of `lease` can.
  virtual core::Result<LeaseStatus> RenewLease(const Lease& lease, double progress,
                                               TimestampMs now_ms, TimestampMs lease_ms) = 0;
  // Fenced completions: kAborted "lease_lost" when the lease is no longer held
  // (expired and requeued, canceled, deleted), and nothing is written.
  virtual core::Status CompletePosesJob(const Lease& lease, const PosesJobResults& results,
                                        TimestampMs now_ms) = 0;
  virtual core::Status CompleteDropJob(const Lease& lease, const DropJobResults& results,
                                       TimestampMs now_ms) = 0;
  // A failed attempt: requeued after `retry_at_ms` while attempts remain and `retryable`,
  // otherwise failed for good (and its model too, for a poses job).
  virtual core::Status FailJob(const Lease& lease, const std::string& error_json, bool retryable,
                               TimestampMs retry_at_ms, TimestampMs now_ms) = 0;
  // The worker saw the cancel request: the job ends canceled.
  virtual core::Status AcknowledgeCancel(const Lease& lease, TimestampMs now_ms) = 0;
  // Queued jobs are canceled at once; running ones get a request their worker honours at its
  // next progress point. Returns the job as it is now. kFailedPrecondition when already final.
  virtual core::Result<JobRecord> CancelJob(const std::string& id, TimestampMs now_ms) = 0;
  // Running jobs whose lease ran out go back to the queue (or fail past their attempts).
  virtual core::Result<int> RequeueExpired(TimestampMs now_ms) = 0;
  // Running jobs of `owner` go back to the queue at once (a draining worker hands them back).
  virtual core::Result<int> ReleaseLeases(const std::string& owner, TimestampMs now_ms) = 0;

  // Drop tests.
  virtual core::Result<DropRunRecord> GetDropRun(const std::string& id) = 0;
  virtual core::Result<std::vector<DropRunRecord>> ListDropRuns(const std::string& model_id) = 0;

  // Cameras.
  virtual core::Result<CameraRecord> CreateCamera(const CameraRecord& camera) = 0;
  virtual core::Result<CameraRecord> GetCamera(const std::string& id) = 0;
  virtual core::Result<std::vector<CameraRecord>> ListCameras() = 0;
  virtual core::Result<CameraRecord> UpdateCamera(const CameraRecord& camera) = 0;
  virtual core::Status DeleteCamera(const std::string& id) = 0;

  // Match indexes (one per model, replaced whole; kNotFound "model" for an unknown model)
  // and camera backgrounds (kNotFound "camera" for an unknown camera). The defaults answer
  // kUnimplemented, for stores that keep neither yet.
  virtual core::Status PutMatchIndex(const MatchIndexRecord& record) {
    return Unimplemented("match indexes", record.model_id);
  }
  virtual core::Result<MatchIndexRecord> GetMatchIndex(const std::string& model_id) {
    return Unimplemented("match indexes", model_id);
  }
  virtual core::Status PutCameraBackground(const CameraBackgroundRecord& record) {
    return Unimplemented("camera backgrounds", record.camera_id);
  }
  virtual core::Result<CameraBackgroundRecord> GetCameraBackground(const std::string& camera_id) {
    return Unimplemented("camera backgrounds", camera_id);
  }
  virtual core::Status DeleteCameraBackground(const std::string& camera_id) {
    return Unimplemented("camera backgrounds", camera_id);
  }

  // API keys.
  virtual core::Status CreateApiKey(const ApiKeyRecord& key) = 0;
  // The key with this SHA-256 (revoked ones too: callers check revoked_ms).
  virtual core::Result<ApiKeyRecord> FindApiKey(const std::string& key_sha256) = 0;
  virtual core::Result<std::vector<ApiKeyRecord>> ListApiKeys() = 0;
  virtual core::Status RevokeApiKey(const std::string& id, TimestampMs now_ms) = 0;

  // Cross-process change notices: `listener` is called on a thread of the store's for every
  // change (ChangeKind) another process commits to the database, until the returned follower
  // is destroyed; not for this store's own. kUnimplemented where the backend has none (SQLite:
  // its readers poll).
  virtual core::Result<std::unique_ptr<ChangeFollower>> FollowChanges(
      std::function<void(const Change&)> listener) {
    (void)listener;
    return Unimplemented("change notices", "follow");
  }

  // Wake-ups of idle workers across processes: `wake` is called on a thread of the store's
  // whenever a process queues a job or hands one back to the queue, until the returned
  // follower is destroyed, and once after each reconnection of its listening connection (the
  // notices sent while it was down are lost; the workers' slow poll is the last fallback).
  // kUnimplemented where the backend has none (SQLite: its workers poll, and a server's own
  // uploads wake its pool directly).
  virtual core::Result<std::unique_ptr<ChangeFollower>> FollowQueue(std::function<void()> wake) {
    (void)wake;
    return Unimplemented("queue notices", "follow");
  }

  // Whether this store is the database's one maintenance leader (the rescuer of expired
  // leases), taking the leadership when nobody holds it; asked at every heartbeat. On a
  // shared database exactly one store holds it at a time, and it passes to another when its
  // holder's connection ends (the process died), or when the holder has not asked again for
  // `lapse` (the process is frozen: SIGSTOP, a paused VM), so that a frozen leader cannot hold
  // up every rescue. The default, for a database one host owns (SQLite): every store leads,
  // and the rescue is idempotent.
  virtual core::Result<bool> LeadMaintenance(std::chrono::milliseconds lapse) {
    (void)lapse;
    return true;
  }

  // Maintenance: flush the write-ahead log into the main file (on shutdown).
  virtual core::Status Checkpoint() = 0;

 private:
  static core::Status Unimplemented(const std::string& what, const std::string& id) {
    return core::UnimplementedError("unimplemented",
                                    "this store keeps no " + what + " (" + id + ")");
  }
};

// A fresh random id with a type prefix: "m_3f9c2a7b1d4e8f60" (16 hex digits of randomness).
std::string NewId(std::string_view prefix);

}  // namespace posedb::storage
