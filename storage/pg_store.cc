#include "storage/pg_store.h"

#include <atomic>
#include <cctype>
#include <chrono>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/mutex.h"
#include "core/sha256.h"
#include "core/thread_annotations.h"
#include "storage/connection_pool.h"
#include "storage/pg_db.h"
#include "storage/pg_schema.h"
#include "storage/pg_statements.h"

namespace posedb::storage {
namespace {

using pg::Connection;
using pg::Params;
using pg::Rows;
using pg::Transaction;

static_assert(kMaxLostLeases == 20, "POSEDB_EXHAUSTED in storage/pg_statements.h says 20");

// The same texts as storage/sqlite_store.cc: callers and the API see no difference.
std::string ErrorJson(const std::string& title, const std::string& detail) {
  const nlohmann::ordered_json error = {{"title", title}, {"detail", detail}};
  return error.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

core::Status NotFound(std::string_view what, const std::string& id) {
  std::string reason(what);
  for (char& c : reason)
    c = c == ' ' ? '_' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return core::NotFoundError(reason + "_not_found", std::string(what) + " " + id + " not found");
}

core::Status LeaseLost(const Lease& lease) {
  return core::AbortedError("lease_lost", "job " + lease.job.id + " attempt " +
                                              std::to_string(lease.attempt) +
                                              " no longer holds its lease");
}

core::Result<Rows> Run(Connection& db, const pg::Statement& statement, const Params& params) {
  return db.Run(statement.name, statement.sql, params);
}

int AsInt(std::int64_t v) { return static_cast<int>(v); }

ModelRecord ReadModel(const Rows& r, int i) {
  ModelRecord m;
  m.id = r.Text(i, 0);
  m.name = r.Text(i, 1);
  m.status = ModelStatusFromName(r.Text(i, 2)).value_or(ModelStatus::kFailed);
  m.format = r.Text(i, 3);
  m.unit = r.Text(i, 4);
  m.options_json = r.Text(i, 5);
  m.sha256 = r.Text(i, 6);
  m.size_bytes = r.Int(i, 7);
  m.summary_json = r.Text(i, 8);
  m.pose_count = AsInt(r.Int(i, 9));
  m.error_json = r.Text(i, 10);
  m.created_ms = r.Int(i, 11);
  m.updated_ms = r.Int(i, 12);
  m.owner_key_id = r.Text(i, 13);
  return m;
}

JobRecord ReadJob(const Rows& r, int i) {
  JobRecord j;
  j.id = r.Text(i, 0);
  j.type = JobTypeFromName(r.Text(i, 1)).value_or(JobType::kPoses);
  j.model_id = r.Text(i, 2);
  j.state = JobStateFromName(r.Text(i, 3)).value_or(JobState::kFailed);
  j.progress = r.Double(i, 4);
  j.attempts = AsInt(r.Int(i, 5));
  j.max_attempts = AsInt(r.Int(i, 6));
  j.lease_owner = r.Text(i, 7);
  j.lease_expires_ms = r.Int(i, 8);
  j.not_before_ms = r.Int(i, 9);
  j.cancel_requested = r.Bool(i, 10);
  j.params_json = r.Text(i, 11);
  j.result_json = r.Text(i, 12);
  j.error_json = r.Text(i, 13);
  j.created_ms = r.Int(i, 14);
  j.started_ms = r.Int(i, 15);
  j.finished_ms = r.Int(i, 16);
  j.failures = AsInt(r.Int(i, 17));
  return j;
}

PoseRecord ReadPose(const Rows& r, int i) {
  PoseRecord p;
  p.model_id = r.Text(i, 0);
  p.index = AsInt(r.Int(i, 1));
  p.probability = r.Double(i, 2);
  for (int k = 0; k < 3; ++k) p.normal[k] = r.Double(i, 3 + k);
  for (int k = 0; k < 16; ++k) p.transform[k] = r.Double(i, 6 + k);
  p.com_height_mm = r.Double(i, 22);
  p.tilt_deg = r.Double(i, 23);
  p.support_area_mm2 = r.Double(i, 24);
  p.symmetry_class = AsInt(r.Int(i, 25));
  p.family_size = AsInt(r.Int(i, 26));
  p.json = r.Text(i, 27);
  p.probability_quasi_static = r.Double(i, 28);
  p.probability_ci95_lo = r.Double(i, 29);
  p.probability_ci95_hi = r.Double(i, 30);
  return p;
}

DropRunRecord ReadDropRun(const Rows& r, int i) {
  DropRunRecord d;
  d.id = r.Text(i, 0);
  d.model_id = r.Text(i, 1);
  d.job_id = r.Text(i, 2);
  d.drops = AsInt(r.Int(i, 3));
  d.type_i = AsInt(r.Int(i, 4));
  d.type_ii = AsInt(r.Int(i, 5));
  d.tv_distance = r.Double(i, 6);
  d.seconds = r.Double(i, 7);
  d.params_json = r.Text(i, 8);
  d.result_json = r.Text(i, 9);
  d.created_ms = r.Int(i, 10);
  return d;
}

ApiKeyRecord ReadApiKey(const Rows& r, int i) {
  return ApiKeyRecord{r.Text(i, 0), r.Text(i, 1), r.Text(i, 2), r.Text(i, 3),
                      r.Text(i, 4), r.Int(i, 5),  r.Int(i, 6)};
}

CameraRecord ReadCamera(const Rows& r, int i) {
  return CameraRecord{r.Text(i, 0), r.Text(i, 1), r.Text(i, 2), r.Int(i, 3), r.Int(i, 4)};
}

// The channels of a schema's change notices (kNotifyChange) and queue notices (kNotifyQueue).
constexpr std::string_view kChangeChannel = "posedb:";
constexpr std::string_view kQueueChannel = "posedb.jobs:";

// Listens on one connection to one channel of a schema and hands every notice's payload to
// `on_notice`, on its own thread. After a lost connection it reconnects and then calls
// `on_reconnect`: the notices sent meanwhile are missed, and its user catches up.
class PgListener final : public ChangeFollower {
 public:
  using OnNotice = std::function<void(const std::string& payload)>;

  PgListener(std::unique_ptr<Connection> db, std::string url, std::string schema,
             std::string_view channel, OnNotice on_notice, std::function<void()> on_reconnect)
      : url_(std::move(url)),
        schema_(std::move(schema)),
        channel_(channel),
        on_notice_(std::move(on_notice)),
        on_reconnect_(std::move(on_reconnect)) {
    thread_ = std::thread([this, first = std::move(db)]() mutable { Run(std::move(first)); });
  }
  ~PgListener() override {
    stop_ = true;
    thread_.join();
  }

  // A connection listening on `channel` of `schema` (the search path's when empty).
  static core::Result<std::unique_ptr<Connection>> Connect(const std::string& url,
                                                           const std::string& schema,
                                                           std::string_view channel) {
    POSEDB_ASSIGN_OR_RETURN(auto db, Connection::Open(url, schema));
    POSEDB_ASSIGN_OR_RETURN(Rows current, Run(*db, pg::kCurrentSchema, Params()));
    POSEDB_RETURN_IF_ERROR(db->Listen(std::string(channel) + current.Text(0, 0)));
    return db;
  }

 private:
  static core::Result<Rows> Run(Connection& db, const pg::Statement& statement,
                                const Params& params) {
    return db.Run(statement.name, statement.sql, params);
  }

  void Run(std::unique_ptr<Connection> db) {
    while (!stop_) {
      if (!db) {
        for (int i = 0; i < 10 && !stop_; ++i) {
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        auto again = Connect(url_, schema_, channel_);
        if (!again.ok()) continue;
        db = std::move(*again);
        if (on_reconnect_) on_reconnect_();
      }
      auto payloads = db->Notifications(200);
      if (!payloads.ok()) {
        db.reset();
        continue;
      }
      for (const std::string& payload : *payloads) on_notice_(payload);
    }
  }

  const std::string url_;
  const std::string schema_;
  const std::string_view channel_;
  const OnNotice on_notice_;
  const std::function<void()> on_reconnect_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A change notice "<instance> <m|c> <id>" for `listener`, unless `instance` (this store) sent
// it.
void DeliverChange(const std::string& payload, const std::string& instance,
                   const std::function<void(const Change&)>& listener) {
  const std::size_t a = payload.find(' ');
  if (a == std::string::npos || a + 3 > payload.size() || payload[a + 2] != ' ') return;
  if (payload.compare(0, a, instance) == 0) return;
  Change change;
  change.kind = payload[a + 1] == 'c' ? ChangeKind::kCamera : ChangeKind::kModel;
  change.id = payload.substr(a + 3);
  listener(change);
}

class PgStore final : public Store {
 public:
  PgStore(std::string url, PgOptions options)
      : url_(url),
        schema_(options.schema),
        pool_(
            options.max_connections,
            [url, schema = options.schema] { return Connection::Open(url, schema); },
            [](const Connection& db) { return db.Reusable(); }) {}

  // The readers of changes poll as well: a reconnection needs nothing more.
  core::Result<std::unique_ptr<ChangeFollower>> FollowChanges(
      std::function<void(const Change&)> listener) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, PgListener::Connect(url_, schema_, kChangeChannel));
    auto deliver = [instance = instance_, listener = std::move(listener)](const std::string& p) {
      DeliverChange(p, instance, listener);
    };
    return std::unique_ptr<ChangeFollower>(std::make_unique<PgListener>(
        std::move(db), url_, schema_, kChangeChannel, std::move(deliver), nullptr));
  }

  // Every notice wakes, this store's own too (another worker pool may share the store); so
  // does a reconnection, for the jobs queued while the connection was down.
  core::Result<std::unique_ptr<ChangeFollower>> FollowQueue(std::function<void()> wake) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, PgListener::Connect(url_, schema_, kQueueChannel));
    auto on_notice = [wake](const std::string&) { wake(); };
    return std::unique_ptr<ChangeFollower>(std::make_unique<PgListener>(
        std::move(db), url_, schema_, kQueueChannel, std::move(on_notice), std::move(wake)));
  }

  // The lock lives on a connection of its own, outside the pool: the session holds it for as
  // long as the connection lasts. A broken connection is dropped (the lock went with it), and
  // the next call tries on a new one, where another store may have taken the lock meanwhile.
  // The lapse is the connection's idle_session_timeout: the server ends a session that has
  // sent nothing for that long, and a leader that asks at every heartbeat never idles so
  // long unless its process stopped running.
  core::Result<bool> LeadMaintenance(std::chrono::milliseconds lapse) override {
    core::MutexLock lock(leader_mu_);
    if (leader_db_ == nullptr) {
      POSEDB_ASSIGN_OR_RETURN(std::unique_ptr<Connection> db, Connection::Open(url_, schema_));
      POSEDB_RETURN_IF_ERROR(
          db->Execute("SET idle_session_timeout = " + std::to_string(lapse.count())));
      leader_db_ = std::move(db);
      leading_ = false;
    }
    auto answer = Run(*leader_db_, leading_ ? pg::kPing : pg::kMaintenanceTryLock, Params());
    if (!answer.ok()) {
      leader_db_.reset();
      leading_ = false;
      return answer.status();
    }
    if (!leading_) leading_ = answer->Bool(0, 0);
    return leading_;
  }

  // Under an advisory lock, so that processes starting together migrate one after another.
  core::Status Migrate() {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_RETURN_IF_ERROR(db->Execute(
        "SELECT pg_advisory_xact_lock(hashtext('posedb.migrate')); CREATE TABLE IF NOT EXISTS "
        "schema_version (version INTEGER NOT NULL); INSERT INTO schema_version (version) SELECT "
        "0 WHERE NOT EXISTS (SELECT 1 FROM schema_version)"));
    POSEDB_ASSIGN_OR_RETURN(Rows version, Run(*db, pg::kVersionGet, Params()));
    const int current = version.empty() ? 0 : AsInt(version.Int(0, 0));
    const int latest = PgLatestSchemaVersion();
    if (current > latest) {
      return core::FailedPreconditionError(
          "schema_too_new", "the database has schema version " + std::to_string(current) +
                                "; this posedb knows up to " + std::to_string(latest) +
                                ": upgrade posedb");
    }
    for (int v = current; v < latest; ++v) {
      POSEDB_RETURN_IF_ERROR(db->Execute(PgMigrations()[v]));
      POSEDB_RETURN_IF_ERROR(Run(*db, pg::kVersionSet, Params().Add(v + 1)).status());
    }
    return tx.Commit();
  }

  // Models.

  core::Result<CreatedModel> CreateModel(const NewModel& in) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    const ModelRecord& m = in.model;
    // The content's own hash, whatever the caller says: blobs are addressed by it.
    const std::string sha256 = core::Sha256Hex(in.original);
    {
      POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
      POSEDB_RETURN_IF_ERROR(PutBlob(*db, sha256, in.original));
      // The insert waits for a concurrent upload of the same content and then inserts
      // nothing: the model is that upload's.
      POSEDB_ASSIGN_OR_RETURN(Rows inserted,
                              Run(*db, pg::kModelInsert,
                                  Params()
                                      .Add(m.id)
                                      .Add(m.name)
                                      .Add(m.format)
                                      .Add(m.unit)
                                      .Add(m.options_json)
                                      .Add(sha256)
                                      .Add(static_cast<std::int64_t>(in.original.size()))
                                      .Add(m.created_ms)
                                      .Add(m.owner_key_id)));
      if (!inserted.empty()) {
        POSEDB_RETURN_IF_ERROR(InsertJob(*db, in.job));
        POSEDB_RETURN_IF_ERROR(tx.Commit());
        CreatedModel out;
        out.created = true;
        POSEDB_ASSIGN_OR_RETURN(out.model, ModelById(*db, m.id));
        POSEDB_ASSIGN_OR_RETURN(out.job, JobById(*db, in.job.id));
        return out;
      }
    }
    POSEDB_ASSIGN_OR_RETURN(
        Rows existing, Run(*db, pg::kModelByContent,
                           Params().Add(sha256).Add(m.unit).Add(m.format).Add(m.options_json)));
    if (existing.empty()) return core::UnavailableError("busy", "the same model was just deleted");
    CreatedModel out;
    out.model = ReadModel(existing, 0);
    POSEDB_ASSIGN_OR_RETURN(out.job, LatestJobOf(*db, out.model.id, JobType::kPoses));
    return out;
  }

  core::Result<ModelRecord> GetModel(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    return ModelById(*db, id);
  }

  core::Result<std::vector<ModelRecord>> ListModels(const Page& page) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r,
                            Run(*db, pg::kModelsPage, Params().Add(page.limit).Add(page.offset)));
    std::vector<ModelRecord> models;
    for (int i = 0; i < r.size(); ++i) models.push_back(ReadModel(r, i));
    return models;
  }

  core::Result<int> CountModels() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kModelsCount, Params()));
    return AsInt(r.Int(0, 0));
  }

  core::Status DeleteModel(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_RETURN_IF_ERROR(
        Run(*db, pg::kJobsCancelOfModel,
            Params().Add(id).Add(
                ErrorJson("Model deleted", "the model was deleted before the job finished")))
            .status());
    POSEDB_ASSIGN_OR_RETURN(Rows removed, Run(*db, pg::kModelDelete, Params().Add(id)));
    if (removed.Affected() == 0) return NotFound("model", id);
    POSEDB_RETURN_IF_ERROR(Notify(*db, 'm', id));
    return tx.Commit();
  }

  core::Result<std::string> GetOriginal(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kModelOriginal, Params().Add(model_id)));
    if (r.empty()) return NotFound("model", model_id);
    return r.Bytes(0, 0);
  }

  // Poses and pictures.

  core::Result<std::vector<PoseRecord>> ListPoses(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kPosesOfModel, Params().Add(model_id)));
    std::vector<PoseRecord> poses;
    for (int i = 0; i < r.size(); ++i) poses.push_back(ReadPose(r, i));
    return poses;
  }

  core::Result<PoseRecord> GetPose(const std::string& model_id, int index) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kPoseGet, Params().Add(model_id).Add(index)));
    if (r.empty()) return NotFound("pose", model_id + "/" + std::to_string(index));
    return ReadPose(r, 0);
  }

  core::Result<RenderRecord> GetRender(const std::string& model_id, int pose_index,
                                       const std::string& kind) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Rows r, Run(*db, pg::kRenderGet, Params().Add(model_id).Add(pose_index).Add(kind)));
    if (r.empty()) {
      return NotFound("image", model_id + "/" + std::to_string(pose_index) + "/" + kind);
    }
    RenderRecord out;
    out.model_id = model_id;
    out.pose_index = pose_index;
    out.kind = kind;
    out.png = r.Bytes(0, 0);
    out.sha256 = r.Text(0, 1);
    out.width = AsInt(r.Int(0, 2));
    out.height = AsInt(r.Int(0, 3));
    out.px_per_mm = r.Double(0, 4);
    out.origin_u = r.Double(0, 5);
    out.origin_v = r.Double(0, 6);
    return out;
  }

  core::Result<std::vector<RenderRecord>> ListRenders(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kRendersOfModel, Params().Add(model_id)));
    std::vector<RenderRecord> renders;
    for (int i = 0; i < r.size(); ++i) {
      RenderRecord out;
      out.model_id = model_id;
      out.pose_index = AsInt(r.Int(i, 0));
      out.kind = r.Text(i, 1);
      out.sha256 = r.Text(i, 2);
      out.width = AsInt(r.Int(i, 3));
      out.height = AsInt(r.Int(i, 4));
      out.px_per_mm = r.Double(i, 5);
      out.origin_u = r.Double(i, 6);
      out.origin_v = r.Double(i, 7);
      renders.push_back(std::move(out));
    }
    return renders;
  }

  // Jobs.

  core::Result<JobRecord> EnqueueJob(const JobRecord& job) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_RETURN_IF_ERROR(InsertJob(*db, job));
    return JobById(*db, job.id);
  }

  core::Result<JobRecord> GetJob(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    return JobById(*db, id);
  }

  core::Result<std::vector<JobRecord>> ListJobs(const Page& page,
                                                const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Rows r, Run(*db, pg::kJobsPage, Params().Add(page.limit).Add(page.offset).Add(model_id)));
    std::vector<JobRecord> jobs;
    for (int i = 0; i < r.size(); ++i) jobs.push_back(ReadJob(r, i));
    return jobs;
  }

  core::Result<QueueCounts> CountJobs() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kJobsByState, Params()));
    QueueCounts counts;
    for (int i = 0; i < r.size(); ++i) {
      const int n = AsInt(r.Int(i, 1));
      switch (JobStateFromName(r.Text(i, 0)).value_or(JobState::kFailed)) {
        case JobState::kQueued:
          counts.queued = n;
          break;
        case JobState::kRunning:
          counts.running = n;
          break;
        case JobState::kSucceeded:
          counts.succeeded = n;
          break;
        case JobState::kFailed:
          counts.failed = n;
          break;
        case JobState::kCanceled:
          counts.canceled = n;
          break;
      }
    }
    return counts;
  }

  core::Result<std::optional<Lease>> ClaimJob(const std::string& owner, TimestampMs now_ms,
                                              TimestampMs lease_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    // One statement picks and takes the job; a row another claimer holds is skipped, not
    // waited for, so claimers on any number of hosts never take the same job.
    POSEDB_ASSIGN_OR_RETURN(Rows claimed,
                            Run(*db, pg::kJobClaim, Params().Add(owner).Add(now_ms).Add(lease_ms)));
    if (claimed.empty()) return std::optional<Lease>();
    Lease lease{ReadJob(claimed, 0), owner, 0};
    lease.attempt = lease.job.attempts;
    if (lease.job.type == JobType::kPoses) {
      POSEDB_RETURN_IF_ERROR(
          SetModelStatus(*db, lease.job.model_id, ModelStatus::kComputing, "", now_ms));
    }
    POSEDB_RETURN_IF_ERROR(tx.Commit());
    return std::optional<Lease>(std::move(lease));
  }

  core::Result<LeaseStatus> RenewLease(const Lease& lease, double progress, TimestampMs now_ms,
                                       TimestampMs lease_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kJobRenew,
                                        Params()
                                            .Add(now_ms + lease_ms)
                                            .Add(progress)
                                            .Add(lease.job.id)
                                            .Add(lease.attempt)
                                            .Add(lease.owner)));
    if (r.empty()) return LeaseStatus::kLost;
    return r.Bool(0, 0) ? LeaseStatus::kCancelRequested : LeaseStatus::kHeld;
  }

  core::Status CompletePosesJob(const Lease& lease, const PosesJobResults& results,
                                TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const bool held, LockIfHeld(*db, lease));
    if (!held) return LeaseLost(lease);
    const std::string& model_id = lease.job.model_id;
    for (const pg::Statement* clear :
         {&pg::kPosesDelete, &pg::kRendersDelete, &pg::kMatchIndexDelete}) {
      POSEDB_RETURN_IF_ERROR(Run(*db, *clear, Params().Add(model_id)).status());
    }
    for (const PoseRecord& pose : results.poses) POSEDB_RETURN_IF_ERROR(InsertPose(*db, pose));
    for (const RenderRecord& r : results.renders) POSEDB_RETURN_IF_ERROR(InsertRender(*db, r));
    if (results.match_index) {
      MatchIndexRecord index = *results.match_index;
      index.model_id = model_id;
      POSEDB_RETURN_IF_ERROR(InsertMatchIndex(*db, index).status());
    }
    POSEDB_RETURN_IF_ERROR(Run(*db, pg::kModelReady,
                               Params()
                                   .Add(results.summary_json)
                                   .Add(static_cast<int>(results.poses.size()))
                                   .Add(now_ms)
                                   .Add(model_id))
                               .status());
    POSEDB_RETURN_IF_ERROR(
        FinishJob(*db, lease, JobState::kSucceeded, results.job_result_json, "", now_ms));
    POSEDB_RETURN_IF_ERROR(Notify(*db, 'm', model_id));
    return tx.Commit();
  }

  core::Status CompleteDropJob(const Lease& lease, const DropJobResults& results,
                               TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const bool held, LockIfHeld(*db, lease));
    if (!held) return LeaseLost(lease);
    const DropRunRecord& run = results.run;
    POSEDB_RETURN_IF_ERROR(Run(*db, pg::kDropInsert,
                               Params()
                                   .Add(run.id)
                                   .Add(run.model_id)
                                   .Add(lease.job.id)
                                   .Add(run.drops)
                                   .Add(run.type_i)
                                   .Add(run.type_ii)
                                   .Add(run.tv_distance)
                                   .Add(run.seconds)
                                   .Add(run.params_json)
                                   .Add(run.result_json)
                                   .Add(now_ms))
                               .status());
    for (const DropCountRecord& c : run.counts) {
      POSEDB_RETURN_IF_ERROR(Run(*db, pg::kDropCountInsert,
                                 Params()
                                     .Add(run.id)
                                     .Add(c.pose_index)
                                     .Add(c.count)
                                     .Add(c.frequency)
                                     .Add(c.ci_low)
                                     .Add(c.ci_high)
                                     .Add(c.probability))
                                 .status());
    }
    for (const RenderRecord& r : results.renders) POSEDB_RETURN_IF_ERROR(InsertRender(*db, r));
    POSEDB_RETURN_IF_ERROR(
        FinishJob(*db, lease, JobState::kSucceeded, results.job_result_json, "", now_ms));
    return tx.Commit();
  }

  core::Status FailJob(const Lease& lease, const std::string& error_json, bool retryable,
                       TimestampMs retry_at_ms, TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const bool held, LockIfHeld(*db, lease));
    if (!held) return LeaseLost(lease);
    POSEDB_ASSIGN_OR_RETURN(Rows count, Run(*db, pg::kJobCountFailure, Params().Add(lease.job.id)));
    const int failures = count.empty() ? lease.job.max_attempts : AsInt(count.Int(0, 0));
    if (retryable && failures < lease.job.max_attempts) {
      POSEDB_RETURN_IF_ERROR(
          Run(*db, pg::kJobRetry, Params().Add(retry_at_ms).Add(error_json).Add(lease.job.id))
              .status());
      if (lease.job.type == JobType::kPoses) {
        POSEDB_RETURN_IF_ERROR(
            SetModelStatus(*db, lease.job.model_id, ModelStatus::kQueued, "", now_ms));
      }
    } else {
      POSEDB_RETURN_IF_ERROR(FinishJob(*db, lease, JobState::kFailed, "", error_json, now_ms));
      if (lease.job.type == JobType::kPoses) {
        POSEDB_RETURN_IF_ERROR(
            SetModelStatus(*db, lease.job.model_id, ModelStatus::kFailed, error_json, now_ms));
        POSEDB_RETURN_IF_ERROR(Notify(*db, 'm', lease.job.model_id));
      }
    }
    return tx.Commit();
  }

  core::Status AcknowledgeCancel(const Lease& lease, TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const bool held, LockIfHeld(*db, lease));
    if (!held) return LeaseLost(lease);
    POSEDB_RETURN_IF_ERROR(FinishJob(*db, lease, JobState::kCanceled, "",
                                     ErrorJson("Canceled", "canceled on request"), now_ms));
    if (lease.job.type == JobType::kPoses) {
      POSEDB_RETURN_IF_ERROR(SetModelStatus(*db, lease.job.model_id, ModelStatus::kFailed,
                                            ErrorJson("Canceled", "the poses job was canceled"),
                                            now_ms));
      POSEDB_RETURN_IF_ERROR(Notify(*db, 'm', lease.job.model_id));
    }
    return tx.Commit();
  }

  core::Result<JobRecord> CancelJob(const std::string& id, TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    // Locked: a claimer skips the row while this decides on its state.
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kJobByIdForUpdate, Params().Add(id)));
    if (r.empty()) return NotFound("job", id);
    const JobRecord job = ReadJob(r, 0);
    if (IsFinal(job.state)) {
      return core::FailedPreconditionError(
          "job_finished", "job " + id + " has already " + std::string(JobStateName(job.state)));
    }
    if (job.state == JobState::kQueued) {
      POSEDB_RETURN_IF_ERROR(
          Run(*db, pg::kJobCancelQueued,
              Params().Add(now_ms).Add(id).Add(ErrorJson("Canceled", "canceled before it ran")))
              .status());
      if (job.type == JobType::kPoses) {
        POSEDB_RETURN_IF_ERROR(SetModelStatus(*db, job.model_id, ModelStatus::kFailed,
                                              ErrorJson("Canceled", "the poses job was canceled"),
                                              now_ms));
        POSEDB_RETURN_IF_ERROR(Notify(*db, 'm', job.model_id));
      }
    } else {
      POSEDB_RETURN_IF_ERROR(Run(*db, pg::kJobCancelRequest, Params().Add(id)).status());
    }
    POSEDB_ASSIGN_OR_RETURN(JobRecord now, JobById(*db, id));
    POSEDB_RETURN_IF_ERROR(tx.Commit());
    return now;
  }

  core::Result<int> RequeueExpired(TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Rows r, Run(*db, pg::kJobsRequeueExpired,
                    Params().Add(now_ms).Add(ErrorJson(
                        "Worker lost", "the worker running it stopped renewing its lease"))));
    return Requeued(*db, r);
  }

  core::Result<int> ReleaseLeases(const std::string& owner, TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Rows r, Run(*db, pg::kJobsReleaseOwner,
                    Params()
                        .Add(now_ms)
                        .Add(ErrorJson("Worker lost", "the server shut down while it ran"))
                        .Add(owner)));
    return Requeued(*db, r);
  }

  // Drop tests.

  core::Result<DropRunRecord> GetDropRun(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kDropById, Params().Add(id)));
    if (r.empty()) return NotFound("drop test", id);
    DropRunRecord run = ReadDropRun(r, 0);
    POSEDB_ASSIGN_OR_RETURN(Rows counts, Run(*db, pg::kDropCounts, Params().Add(id)));
    for (int i = 0; i < counts.size(); ++i) {
      run.counts.push_back({AsInt(counts.Int(i, 0)), AsInt(counts.Int(i, 1)), counts.Double(i, 2),
                            counts.Double(i, 3), counts.Double(i, 4), counts.Double(i, 5)});
    }
    return run;
  }

  core::Result<std::vector<DropRunRecord>> ListDropRuns(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kDropsOfModel, Params().Add(model_id)));
    std::vector<DropRunRecord> runs;
    for (int i = 0; i < r.size(); ++i) runs.push_back(ReadDropRun(r, i));
    return runs;
  }

  // Cameras.

  core::Result<CameraRecord> CreateCamera(const CameraRecord& camera) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_RETURN_IF_ERROR(Run(*db, pg::kCameraInsert,
                               Params()
                                   .Add(camera.id)
                                   .Add(camera.name)
                                   .Add(camera.calibration_json)
                                   .Add(camera.created_ms))
                               .status());
    POSEDB_RETURN_IF_ERROR(Notify(*db, 'c', camera.id));
    return CameraById(*db, camera.id);
  }

  core::Result<CameraRecord> GetCamera(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    return CameraById(*db, id);
  }

  core::Result<std::vector<CameraRecord>> ListCameras() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kCamerasList, Params()));
    std::vector<CameraRecord> cameras;
    for (int i = 0; i < r.size(); ++i) cameras.push_back(ReadCamera(r, i));
    return cameras;
  }

  core::Result<CameraRecord> UpdateCamera(const CameraRecord& camera) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kCameraUpdate,
                                        Params()
                                            .Add(camera.name)
                                            .Add(camera.calibration_json)
                                            .Add(camera.updated_ms)
                                            .Add(camera.id)));
    if (r.Affected() == 0) return NotFound("camera", camera.id);
    POSEDB_RETURN_IF_ERROR(Notify(*db, 'c', camera.id));
    return CameraById(*db, camera.id);
  }

  core::Status DeleteCamera(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kCameraDelete, Params().Add(id)));
    if (r.Affected() == 0) return NotFound("camera", id);
    return Notify(*db, 'c', id);
  }

  // Match indexes and camera backgrounds.

  core::Status PutMatchIndex(const MatchIndexRecord& record) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const std::int64_t changed, InsertMatchIndex(*db, record));
    // Rolled back, the blob put for it too.
    if (changed == 0) return NotFound("model", record.model_id);
    return tx.Commit();
  }

  core::Result<std::string> GetBlob(const std::string& sha256) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kBlobGet, Params().Add(sha256)));
    if (r.empty()) return NotFound("blob", sha256);
    return r.Bytes(0, 0);
  }

  core::Result<MatchIndexRecord> GetMatchIndex(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kMatchIndexGet, Params().Add(model_id)));
    if (r.empty()) {
      return core::NotFoundError("match_index", "model " + model_id + " has no stored match index");
    }
    MatchIndexRecord out;
    out.model_id = model_id;
    out.format_version = AsInt(r.Int(0, 0));
    out.source_sha256 = r.Text(0, 1);
    out.features = r.Bytes(0, 2);
    out.created_ms = r.Int(0, 3);
    return out;
  }

  core::Status PutCameraBackground(const CameraBackgroundRecord& record) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kBackgroundUpsert,
                                        Params()
                                            .Add(record.camera_id)
                                            .AddBytes(record.image)
                                            .Add(record.width)
                                            .Add(record.height)
                                            .Add(record.sha256)
                                            .Add(record.updated_ms)));
    if (r.Affected() == 0) return NotFound("camera", record.camera_id);
    return Notify(*db, 'c', record.camera_id);
  }

  core::Result<CameraBackgroundRecord> GetCameraBackground(const std::string& camera_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kBackgroundGet, Params().Add(camera_id)));
    if (r.empty()) {
      return core::NotFoundError("background", "camera " + camera_id + " has no background frame");
    }
    CameraBackgroundRecord out;
    out.camera_id = camera_id;
    out.image = r.Bytes(0, 0);
    out.width = AsInt(r.Int(0, 1));
    out.height = AsInt(r.Int(0, 2));
    out.sha256 = r.Text(0, 3);
    out.updated_ms = r.Int(0, 4);
    return out;
  }

  core::Status DeleteCameraBackground(const std::string& camera_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kBackgroundDelete, Params().Add(camera_id)));
    if (r.Affected() == 0) {
      return core::NotFoundError("background", "camera " + camera_id + " has no background frame");
    }
    return Notify(*db, 'c', camera_id);
  }

  // API keys.

  core::Status CreateApiKey(const ApiKeyRecord& key) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    return Run(*db, pg::kKeyInsert,
               Params()
                   .Add(key.id)
                   .Add(key.name)
                   .Add(key.role)
                   .Add(key.key_sha256)
                   .Add(key.prefix)
                   .Add(key.created_ms))
        .status();
  }

  core::Result<ApiKeyRecord> FindApiKey(const std::string& key_sha256) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kKeyBySha256, Params().Add(key_sha256)));
    if (r.empty()) return core::NotFoundError("api_key", "no such API key");
    return ReadApiKey(r, 0);
  }

  core::Result<std::vector<ApiKeyRecord>> ListApiKeys() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kKeysList, Params()));
    std::vector<ApiKeyRecord> keys;
    for (int i = 0; i < r.size(); ++i) keys.push_back(ReadApiKey(r, i));
    return keys;
  }

  core::Status RevokeApiKey(const std::string& id, TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(*db, pg::kKeyRevoke, Params().Add(now_ms).Add(id)));
    if (r.Affected() == 0) return NotFound("API key", id);
    return core::OkStatus();
  }

  // PostgreSQL checkpoints by itself; nothing is left in a file of this process.
  core::Status Checkpoint() override { return core::OkStatus(); }

 private:
  // Tells the other processes' followers that a model or camera changed; inside a
  // transaction, at its commit.
  core::Status Notify(Connection& db, char kind, const std::string& id) {
    std::string payload = instance_;
    payload.append(1, ' ').append(1, kind).append(1, ' ').append(id);
    return Run(db, pg::kNotifyChange, Params().Add(payload)).status();
  }

  core::Result<ModelRecord> ModelById(Connection& db, const std::string& id) {
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(db, pg::kModelById, Params().Add(id)));
    if (r.empty()) return NotFound("model", id);
    return ReadModel(r, 0);
  }

  core::Result<JobRecord> JobById(Connection& db, const std::string& id) {
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(db, pg::kJobById, Params().Add(id)));
    if (r.empty()) return NotFound("job", id);
    return ReadJob(r, 0);
  }

  core::Result<JobRecord> LatestJobOf(Connection& db, const std::string& model_id, JobType type) {
    POSEDB_ASSIGN_OR_RETURN(
        Rows r, Run(db, pg::kJobLatestOfModel, Params().Add(model_id).Add(JobTypeName(type))));
    if (r.empty()) return NotFound("job of model", model_id);
    return ReadJob(r, 0);
  }

  core::Result<CameraRecord> CameraById(Connection& db, const std::string& id) {
    POSEDB_ASSIGN_OR_RETURN(Rows r, Run(db, pg::kCameraById, Params().Add(id)));
    if (r.empty()) return NotFound("camera", id);
    return ReadCamera(r, 0);
  }

  core::Status InsertJob(Connection& db, const JobRecord& j) {
    POSEDB_RETURN_IF_ERROR(Run(db, pg::kJobInsert,
                               Params()
                                   .Add(j.id)
                                   .Add(JobTypeName(j.type))
                                   .Add(j.model_id)
                                   .Add(j.max_attempts)
                                   .Add(j.params_json.empty() ? std::string("{}") : j.params_json)
                                   .Add(j.created_ms))
                               .status());
    return NotifyQueue(db);
  }

  // The count of jobs a rescue or a release put back in the queue, of which the idle workers
  // hear.
  core::Result<int> Requeued(Connection& db, const Rows& count) {
    const int requeued = AsInt(count.Int(0, 0));
    if (requeued > 0) POSEDB_RETURN_IF_ERROR(NotifyQueue(db));
    return requeued;
  }

  // Wakes the idle workers of every process (Store::FollowQueue); inside a transaction, at its
  // commit.
  core::Status NotifyQueue(Connection& db) { return Run(db, pg::kNotifyQueue, Params()).status(); }

  core::Status InsertPose(Connection& db, const PoseRecord& p) {
    Params params;
    params.Add(p.model_id).Add(p.index).Add(p.probability);
    for (double n : p.normal) params.Add(n);
    for (double t : p.transform) params.Add(t);
    params.Add(p.com_height_mm).Add(p.tilt_deg).Add(p.support_area_mm2);
    params.Add(p.symmetry_class).Add(p.family_size).Add(p.json);
    params.Add(p.probability_quasi_static).Add(p.probability_ci95_lo).Add(p.probability_ci95_hi);
    return Run(db, pg::kPoseInsert, params).status();
  }

  // Replaces the model's match index; returns the rows changed, 0 when the model is gone.
  // Inside the caller's transaction.
  core::Result<std::int64_t> InsertMatchIndex(Connection& db, const MatchIndexRecord& r) {
    const std::string sha256 = core::Sha256Hex(r.features);
    POSEDB_RETURN_IF_ERROR(PutBlob(db, sha256, r.features));
    POSEDB_ASSIGN_OR_RETURN(Rows rows, Run(db, pg::kMatchIndexUpsert,
                                           Params()
                                               .Add(r.model_id)
                                               .Add(r.format_version)
                                               .Add(r.source_sha256)
                                               .Add(sha256)
                                               .Add(r.created_ms)));
    return rows.Affected();
  }

  // Stores the bytes once under their SHA-256 (and locks the row until the caller commits).
  core::Status PutBlob(Connection& db, const std::string& sha256, std::string_view bytes) {
    return Run(db, pg::kBlobPut,
               Params().Add(sha256).AddBytes(bytes).Add(static_cast<std::int64_t>(bytes.size())))
        .status();
  }

  // The render's sha256 column is its PNG's own hash, whatever the record says.
  core::Status InsertRender(Connection& db, const RenderRecord& r) {
    const std::string sha256 = core::Sha256Hex(r.png);
    POSEDB_RETURN_IF_ERROR(PutBlob(db, sha256, r.png));
    return Run(db, pg::kRenderUpsert,
               Params()
                   .Add(r.model_id)
                   .Add(r.pose_index)
                   .Add(r.kind)
                   .Add(sha256)
                   .Add(r.width)
                   .Add(r.height)
                   .Add(r.px_per_mm)
                   .Add(r.origin_u)
                   .Add(r.origin_v))
        .status();
  }

  core::Status SetModelStatus(Connection& db, const std::string& id, ModelStatus status,
                              const std::string& error_json, TimestampMs now_ms) {
    return Run(db, pg::kModelSetStatus,
               Params().Add(ModelStatusName(status)).Add(error_json).Add(now_ms).Add(id))
        .status();
  }

  // The fence: the job is running, on this attempt, under this owner, and its row stays
  // locked until the transaction ends. Under READ COMMITTED a plain check followed by writes
  // would race a rescuer requeueing the job in between.
  core::Result<bool> LockIfHeld(Connection& db, const Lease& lease) {
    POSEDB_ASSIGN_OR_RETURN(
        Rows r,
        Run(db, pg::kJobHeld, Params().Add(lease.job.id).Add(lease.attempt).Add(lease.owner)));
    return !r.empty();
  }

  core::Status FinishJob(Connection& db, const Lease& lease, JobState state,
                         const std::string& result_json, const std::string& error_json,
                         TimestampMs now_ms) {
    return Run(db, pg::kJobFinish,
               Params()
                   .Add(JobStateName(state))
                   .Add(result_json)
                   .Add(error_json)
                   .Add(now_ms)
                   .Add(lease.job.id)
                   .Add(lease.attempt))
        .status();
  }

  const std::string url_;
  const std::string schema_;
  // Marks this store's own change notices, which its follower skips.
  const std::string instance_ = NewId("s");
  ConnectionPool<Connection> pool_;
  core::Mutex leader_mu_;
  // The connection that holds the maintenance lock while leading_, or asks for it.
  std::unique_ptr<Connection> leader_db_ GUARDED_BY(leader_mu_);
  bool leading_ GUARDED_BY(leader_mu_) = false;
};

}  // namespace

int PgLatestSchemaVersion() { return static_cast<int>(PgMigrations().size()); }

core::Result<std::unique_ptr<Store>> OpenPostgresStore(const std::string& url,
                                                       const PgOptions& options) {
  auto store = std::make_unique<PgStore>(url, options);
  POSEDB_RETURN_IF_ERROR(store->Migrate());
  return std::unique_ptr<Store>(std::move(store));
}

core::Status DropPostgresSchema(const std::string& url, const std::string& schema) {
  POSEDB_ASSIGN_OR_RETURN(auto db, Connection::Open(url, ""));
  POSEDB_ASSIGN_OR_RETURN(
      Rows r, db->Run("drop_schema", "SELECT format('DROP SCHEMA IF EXISTS %I CASCADE', $1::text)",
                      Params().Add(schema)));
  return db->Execute(r.Text(0, 0));
}

}  // namespace posedb::storage
