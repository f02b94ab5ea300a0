#include "storage/sqlite_store.h"

#include <cctype>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/mutex.h"
#include "core/sha256.h"
#include "core/thread_annotations.h"
#include "storage/connection_pool.h"
#include "storage/schema.h"
#include "storage/sqlite_db.h"
#include "storage/sqlite_reserve.h"

namespace posedb::storage {
namespace {

using sqlite::Connection;
using sqlite::Statement;
using sqlite::Transaction;

constexpr std::string_view kModelColumns =
    "id, name, status, format, unit, options_json, sha256, size_bytes, summary_json, "
    "pose_count, error_json, created_ms, updated_ms, owner_key_id";
constexpr std::string_view kKeyColumns =
    "id, name, role, key_sha256, prefix, created_ms, revoked_ms";
constexpr std::string_view kJobColumns =
    "id, type, model_id, state, progress, attempts, max_attempts, lease_owner, "
    "lease_expires_ms, not_before_ms, cancel_requested, params_json, result_json, error_json, "
    "created_ms, started_ms, finished_ms, failures";
constexpr std::string_view kPoseColumns =
    "model_id, idx, probability, normal_x, normal_y, normal_z, t00, t01, t02, t03, t10, t11, "
    "t12, t13, t20, t21, t22, t23, t30, t31, t32, t33, com_height_mm, tilt_deg, "
    "support_area_mm2, symmetry_class, family_size, json, probability_quasi_static, "
    "probability_ci_low, probability_ci_high";
constexpr std::string_view kDropColumns =
    "id, model_id, job_id, drops, type_i, type_ii, tv_distance, seconds, params_json, "
    "result_json, created_ms";

// The error of a job or model that storage itself ends ({"title", "detail"}, the fields the
// API shows), built by nlohmann so that any text in it is escaped and the result parses; bytes
// that are not UTF-8 become U+FFFD.
std::string ErrorJson(const std::string& title, const std::string& detail) {
  const nlohmann::ordered_json error = {{"title", title}, {"detail", detail}};
  return error.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

std::string Sql(std::string_view a, std::string_view b = "", std::string_view c = "") {
  std::string sql(a);
  sql += b;
  sql += c;
  return sql;
}

ModelRecord ReadModel(const Statement& s) {
  ModelRecord m;
  m.id = s.Text(0);
  m.name = s.Text(1);
  m.status = ModelStatusFromName(s.Text(2)).value_or(ModelStatus::kFailed);
  m.format = s.Text(3);
  m.unit = s.Text(4);
  m.options_json = s.Text(5);
  m.sha256 = s.Text(6);
  m.size_bytes = s.Int(7);
  m.summary_json = s.Text(8);
  m.pose_count = static_cast<int>(s.Int(9));
  m.error_json = s.Text(10);
  m.created_ms = s.Int(11);
  m.updated_ms = s.Int(12);
  m.owner_key_id = s.Text(13);
  return m;
}

JobRecord ReadJob(const Statement& s) {
  JobRecord j;
  j.id = s.Text(0);
  j.type = JobTypeFromName(s.Text(1)).value_or(JobType::kPoses);
  j.model_id = s.Text(2);
  j.state = JobStateFromName(s.Text(3)).value_or(JobState::kFailed);
  j.progress = s.Double(4);
  j.attempts = static_cast<int>(s.Int(5));
  j.max_attempts = static_cast<int>(s.Int(6));
  j.lease_owner = s.Text(7);
  j.lease_expires_ms = s.Int(8);
  j.not_before_ms = s.Int(9);
  j.cancel_requested = s.Int(10) != 0;
  j.params_json = s.Text(11);
  j.result_json = s.Text(12);
  j.error_json = s.Text(13);
  j.created_ms = s.Int(14);
  j.started_ms = s.Int(15);
  j.finished_ms = s.Int(16);
  j.failures = static_cast<int>(s.Int(17));
  return j;
}

PoseRecord ReadPose(const Statement& s) {
  PoseRecord p;
  p.model_id = s.Text(0);
  p.index = static_cast<int>(s.Int(1));
  p.probability = s.Double(2);
  for (int k = 0; k < 3; ++k) p.normal[k] = s.Double(3 + k);
  for (int k = 0; k < 16; ++k) p.transform[k] = s.Double(6 + k);
  p.com_height_mm = s.Double(22);
  p.tilt_deg = s.Double(23);
  p.support_area_mm2 = s.Double(24);
  p.symmetry_class = static_cast<int>(s.Int(25));
  p.family_size = static_cast<int>(s.Int(26));
  p.json = s.Text(27);
  p.probability_quasi_static = s.Double(28);
  p.probability_ci95_lo = s.Double(29);
  p.probability_ci95_hi = s.Double(30);
  return p;
}

DropRunRecord ReadDropRun(const Statement& s) {
  DropRunRecord d;
  d.id = s.Text(0);
  d.model_id = s.Text(1);
  d.job_id = s.Text(2);
  d.drops = static_cast<int>(s.Int(3));
  d.type_i = static_cast<int>(s.Int(4));
  d.type_ii = static_cast<int>(s.Int(5));
  d.tv_distance = s.Double(6);
  d.seconds = s.Double(7);
  d.params_json = s.Text(8);
  d.result_json = s.Text(9);
  d.created_ms = s.Int(10);
  return d;
}

ApiKeyRecord ReadApiKey(const Statement& s) {
  return ApiKeyRecord{s.Text(0), s.Text(1), s.Text(2), s.Text(3), s.Text(4), s.Int(5), s.Int(6)};
}

CameraRecord ReadCamera(const Statement& s) {
  return CameraRecord{s.Text(0), s.Text(1), s.Text(2), s.Int(3), s.Int(4)};
}

// Reason "<what>_not_found" with spaces as underscores ("drop_test_not_found"): reasons end
// up in problem type URNs, which have no spaces.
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

class SqliteStore final : public Store {
 public:
  SqliteStore(std::string path, SqliteOptions options)
      : pool_(
            options.max_connections,
            [path, busy_ms = options.busy_timeout_ms] { return Connection::Open(path, busy_ms); }),
        reserve_(path, options.reserve_bytes) {}

  core::Status Migrate() {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement version, db->Prepare("PRAGMA user_version"));
    POSEDB_ASSIGN_OR_RETURN(const bool row, version.Step());
    const int current = row ? static_cast<int>(version.Int(0)) : 0;
    const int latest = LatestSchemaVersion();
    if (current > latest) {
      return core::FailedPreconditionError(
          "schema_too_new", "the database has schema version " + std::to_string(current) +
                                "; this posedb knows up to " + std::to_string(latest) +
                                ": upgrade posedb");
    }
    for (int v = current; v < latest; ++v) {
      POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
      POSEDB_RETURN_IF_ERROR(db->Execute(Migrations()[v]));
      POSEDB_RETURN_IF_ERROR(db->Execute("PRAGMA user_version = " + std::to_string(v + 1)));
      POSEDB_RETURN_IF_ERROR(tx.Commit());
    }
    return core::OkStatus();
  }

  void RestoreReserve() { reserve_.RestoreIfRoom(); }

  // Models.

  core::Result<CreatedModel> CreateModel(const NewModel& in) override {
    // Uploads are what fills a disk: the reserve, when a delete used it, comes back first.
    reserve_.RestoreIfRoom();
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    // The content's own hash, whatever the caller says: blobs are addressed by it.
    const std::string sha256 = core::Sha256Hex(in.original);
    {
      POSEDB_ASSIGN_OR_RETURN(
          Statement existing,
          db->Prepare(Sql("SELECT ", kModelColumns,
                          " FROM models WHERE sha256 = ?1 AND unit = ?2 AND format = ?3 AND "
                          "options_json = ?4")));
      existing.Bind(1, sha256).Bind(2, in.model.unit).Bind(3, in.model.format);
      existing.Bind(4, in.model.options_json);
      POSEDB_ASSIGN_OR_RETURN(const bool found, existing.Step());
      if (found) {
        CreatedModel out;
        out.model = ReadModel(existing);
        POSEDB_ASSIGN_OR_RETURN(out.job, LatestJobOf(*db, out.model.id, JobType::kPoses));
        return out;
      }
    }
    const ModelRecord& m = in.model;
    POSEDB_RETURN_IF_ERROR(PutBlob(*db, sha256, in.original));
    POSEDB_ASSIGN_OR_RETURN(
        Statement insert,
        db->Prepare("INSERT INTO models (id, name, status, format, unit, options_json, sha256, "
                    "size_bytes, created_ms, updated_ms, owner_key_id) VALUES "
                    "(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?9, ?10)"));
    insert.Bind(1, m.id).Bind(2, m.name).Bind(3, ModelStatusName(ModelStatus::kQueued));
    insert.Bind(4, m.format).Bind(5, m.unit).Bind(6, m.options_json).Bind(7, sha256);
    insert.Bind(8, static_cast<std::int64_t>(in.original.size()));
    insert.Bind(9, m.created_ms).Bind(10, m.owner_key_id);
    POSEDB_RETURN_IF_ERROR(insert.Run());
    POSEDB_RETURN_IF_ERROR(InsertJob(*db, in.job));
    POSEDB_RETURN_IF_ERROR(tx.Commit());
    CreatedModel out;
    out.created = true;
    POSEDB_ASSIGN_OR_RETURN(out.model, ModelById(*db, m.id));
    POSEDB_ASSIGN_OR_RETURN(out.job, JobById(*db, in.job.id));
    return out;
  }

  core::Result<ModelRecord> GetModel(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    return ModelById(*db, id);
  }

  core::Result<std::vector<ModelRecord>> ListModels(const Page& page) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db->Prepare(Sql("SELECT ", kModelColumns,
                                            " FROM models ORDER BY created_ms DESC, id LIMIT ?1 "
                                            "OFFSET ?2")));
    s.Bind(1, page.limit).Bind(2, page.offset);
    std::vector<ModelRecord> models;
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      models.push_back(ReadModel(s));
    }
    return models;
  }

  core::Result<int> CountModels() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    return CountOf(*db, "SELECT COUNT(*) FROM models");
  }

  // On a full disk the delete releases the disk reserve and tries again; the pages it frees
  // then go back to the file system, and the reserve is made again when there is room.
  core::Status DeleteModel(const std::string& id) override {
    core::Status deleted = RemoveModel(id, /*release_reserve=*/false);
    if (deleted.code() == core::StatusCode::kDiskFull && reserve_.Held()) {
      deleted = RemoveModel(id, /*release_reserve=*/true);
    }
    if (!deleted.ok()) return deleted;
    ReclaimFreePages();
    reserve_.RestoreIfRoom();
    return core::OkStatus();
  }

  core::Result<std::string> GetOriginal(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s, db->Prepare("SELECT b.bytes FROM models m JOIN blobs b ON "
                                                     "b.sha256 = m.sha256 WHERE m.id = ?1"));
    s.Bind(1, model_id);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("model", model_id);
    return s.Blob(0);
  }

  // Poses and pictures.

  core::Result<std::vector<PoseRecord>> ListPoses(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare(Sql("SELECT ", kPoseColumns, " FROM poses WHERE model_id = ?1 ORDER BY idx")));
    s.Bind(1, model_id);
    std::vector<PoseRecord> poses;
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      poses.push_back(ReadPose(s));
    }
    return poses;
  }

  core::Result<PoseRecord> GetPose(const std::string& model_id, int index) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare(Sql("SELECT ", kPoseColumns, " FROM poses WHERE model_id = ?1 AND idx = ?2")));
    s.Bind(1, model_id).Bind(2, index);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("pose", model_id + "/" + std::to_string(index));
    return ReadPose(s);
  }

  core::Result<RenderRecord> GetRender(const std::string& model_id, int pose_index,
                                       const std::string& kind) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare("SELECT b.bytes, r.sha256, width, height, px_per_mm, origin_u, origin_v "
                    "FROM renders r JOIN blobs b ON b.sha256 = r.sha256 WHERE model_id = ?1 AND "
                    "pose_index = ?2 AND kind = ?3"));
    s.Bind(1, model_id).Bind(2, pose_index).Bind(3, kind);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("image", model_id + "/" + std::to_string(pose_index) + "/" + kind);
    RenderRecord r;
    r.model_id = model_id;
    r.pose_index = pose_index;
    r.kind = kind;
    r.png = s.Blob(0);
    r.sha256 = s.Text(1);
    r.width = static_cast<int>(s.Int(2));
    r.height = static_cast<int>(s.Int(3));
    r.px_per_mm = s.Double(4);
    r.origin_u = s.Double(5);
    r.origin_v = s.Double(6);
    return r;
  }

  core::Result<std::vector<RenderRecord>> ListRenders(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare("SELECT pose_index, kind, sha256, width, height, px_per_mm, origin_u, "
                    "origin_v FROM renders WHERE model_id = ?1 ORDER BY pose_index, kind"));
    s.Bind(1, model_id);
    std::vector<RenderRecord> renders;
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      RenderRecord r;
      r.model_id = model_id;
      r.pose_index = static_cast<int>(s.Int(0));
      r.kind = s.Text(1);
      r.sha256 = s.Text(2);
      r.width = static_cast<int>(s.Int(3));
      r.height = static_cast<int>(s.Int(4));
      r.px_per_mm = s.Double(5);
      r.origin_u = s.Double(6);
      r.origin_v = s.Double(7);
      renders.push_back(std::move(r));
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
        Statement s,
        db->Prepare(Sql("SELECT ", kJobColumns,
                        " FROM jobs WHERE (?3 = '' OR model_id = ?3) ORDER BY created_ms DESC, "
                        "id LIMIT ?1 OFFSET ?2")));
    s.Bind(1, page.limit).Bind(2, page.offset).Bind(3, model_id);
    std::vector<JobRecord> jobs;
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      jobs.push_back(ReadJob(s));
    }
    return jobs;
  }

  core::Result<QueueCounts> CountJobs() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db->Prepare("SELECT state, COUNT(*) FROM jobs GROUP BY state"));
    QueueCounts counts;
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      const int n = static_cast<int>(s.Int(1));
      switch (JobStateFromName(s.Text(0)).value_or(JobState::kFailed)) {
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
    // One statement picks and takes the job, so two workers can never claim the same one.
    POSEDB_ASSIGN_OR_RETURN(
        Statement claim,
        db->Prepare(Sql("UPDATE jobs SET state = 'running', attempts = attempts + 1, "
                        "lease_owner = ?1, lease_expires_ms = ?2 + ?3, progress = 0, "
                        "started_ms = CASE WHEN started_ms = 0 THEN ?2 ELSE started_ms END "
                        "WHERE id = (SELECT id FROM jobs WHERE state = 'queued' AND "
                        "not_before_ms <= ?2 ORDER BY created_ms, id LIMIT 1) RETURNING ",
                        kJobColumns)));
    claim.Bind(1, owner).Bind(2, now_ms).Bind(3, lease_ms);
    POSEDB_ASSIGN_OR_RETURN(const bool row, claim.Step());
    if (!row) return std::optional<Lease>();
    Lease lease{ReadJob(claim), owner, 0};
    lease.attempt = lease.job.attempts;
    POSEDB_RETURN_IF_ERROR(claim.Run());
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
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare("UPDATE jobs SET lease_expires_ms = ?1, progress = MAX(progress, ?2) WHERE "
                    "id = ?3 AND state = 'running' AND attempts = ?4 AND lease_owner = ?5 "
                    "RETURNING cancel_requested"));
    s.Bind(1, now_ms + lease_ms).Bind(2, progress).Bind(3, lease.job.id).Bind(4, lease.attempt);
    s.Bind(5, lease.owner);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return LeaseStatus::kLost;
    const bool cancel = s.Int(0) != 0;
    POSEDB_RETURN_IF_ERROR(s.Run());
    return cancel ? LeaseStatus::kCancelRequested : LeaseStatus::kHeld;
  }

  core::Status CompletePosesJob(const Lease& lease, const PosesJobResults& results,
                                TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const bool held, StillHeld(*db, lease));
    if (!held) return LeaseLost(lease);
    const std::string& model_id = lease.job.model_id;
    for (const char* table : {"poses", "renders", "match_index"}) {
      POSEDB_ASSIGN_OR_RETURN(Statement clear,
                              db->Prepare(Sql("DELETE FROM ", table, " WHERE model_id = ?1")));
      POSEDB_RETURN_IF_ERROR(clear.Bind(1, model_id).Run());
    }
    for (const PoseRecord& pose : results.poses) POSEDB_RETURN_IF_ERROR(InsertPose(*db, pose));
    for (const RenderRecord& r : results.renders) POSEDB_RETURN_IF_ERROR(InsertRender(*db, r));
    if (results.match_index) {
      MatchIndexRecord index = *results.match_index;
      index.model_id = model_id;
      POSEDB_RETURN_IF_ERROR(InsertMatchIndex(*db, index).status());
    }
    POSEDB_ASSIGN_OR_RETURN(
        Statement model,
        db->Prepare("UPDATE models SET status = 'ready', summary_json = ?1, pose_count = ?2, "
                    "error_json = '', updated_ms = ?3 WHERE id = ?4"));
    model.Bind(1, results.summary_json).Bind(2, static_cast<int>(results.poses.size()));
    POSEDB_RETURN_IF_ERROR(model.Bind(3, now_ms).Bind(4, model_id).Run());
    POSEDB_RETURN_IF_ERROR(
        FinishJob(*db, lease, JobState::kSucceeded, results.job_result_json, "", now_ms));
    return tx.Commit();
  }

  core::Status CompleteDropJob(const Lease& lease, const DropJobResults& results,
                               TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const bool held, StillHeld(*db, lease));
    if (!held) return LeaseLost(lease);
    const DropRunRecord& run = results.run;
    POSEDB_ASSIGN_OR_RETURN(
        Statement insert,
        db->Prepare(Sql("INSERT INTO drop_runs (", kDropColumns,
                        ") VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)")));
    insert.Bind(1, run.id).Bind(2, run.model_id).Bind(3, lease.job.id).Bind(4, run.drops);
    insert.Bind(5, run.type_i).Bind(6, run.type_ii).Bind(7, run.tv_distance);
    insert.Bind(8, run.seconds).Bind(9, run.params_json).Bind(10, run.result_json);
    POSEDB_RETURN_IF_ERROR(insert.Bind(11, now_ms).Run());
    for (const DropCountRecord& c : run.counts) {
      POSEDB_ASSIGN_OR_RETURN(
          Statement count,
          db->Prepare("INSERT INTO drop_counts (drop_id, pose_index, count, frequency, ci_low, "
                      "ci_high, probability) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)"));
      count.Bind(1, run.id).Bind(2, c.pose_index).Bind(3, c.count).Bind(4, c.frequency);
      POSEDB_RETURN_IF_ERROR(
          count.Bind(5, c.ci_low).Bind(6, c.ci_high).Bind(7, c.probability).Run());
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
    POSEDB_ASSIGN_OR_RETURN(const bool held, StillHeld(*db, lease));
    if (!held) return LeaseLost(lease);
    POSEDB_ASSIGN_OR_RETURN(Statement count,
                            db->Prepare("UPDATE jobs SET failures = failures + 1 WHERE id = ?1 "
                                        "RETURNING failures"));
    count.Bind(1, lease.job.id);
    POSEDB_ASSIGN_OR_RETURN(const bool counted, count.Step());
    const int failures = counted ? static_cast<int>(count.Int(0)) : lease.job.max_attempts;
    POSEDB_RETURN_IF_ERROR(count.Run());
    if (retryable && failures < lease.job.max_attempts) {
      POSEDB_ASSIGN_OR_RETURN(
          Statement retry,
          db->Prepare("UPDATE jobs SET state = 'queued', lease_owner = '', lease_expires_ms = 0, "
                      "not_before_ms = ?1, error_json = ?2 WHERE id = ?3"));
      POSEDB_RETURN_IF_ERROR(
          retry.Bind(1, retry_at_ms).Bind(2, error_json).Bind(3, lease.job.id).Run());
      if (lease.job.type == JobType::kPoses) {
        POSEDB_RETURN_IF_ERROR(
            SetModelStatus(*db, lease.job.model_id, ModelStatus::kQueued, "", now_ms));
      }
    } else {
      POSEDB_RETURN_IF_ERROR(FinishJob(*db, lease, JobState::kFailed, "", error_json, now_ms));
      if (lease.job.type == JobType::kPoses) {
        POSEDB_RETURN_IF_ERROR(
            SetModelStatus(*db, lease.job.model_id, ModelStatus::kFailed, error_json, now_ms));
      }
    }
    return tx.Commit();
  }

  core::Status AcknowledgeCancel(const Lease& lease, TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const bool held, StillHeld(*db, lease));
    if (!held) return LeaseLost(lease);
    POSEDB_RETURN_IF_ERROR(FinishJob(*db, lease, JobState::kCanceled, "",
                                     ErrorJson("Canceled", "canceled on request"), now_ms));
    if (lease.job.type == JobType::kPoses) {
      POSEDB_RETURN_IF_ERROR(SetModelStatus(*db, lease.job.model_id, ModelStatus::kFailed,
                                            ErrorJson("Canceled", "the poses job was canceled"),
                                            now_ms));
    }
    return tx.Commit();
  }

  core::Result<JobRecord> CancelJob(const std::string& id, TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(JobRecord job, JobById(*db, id));
    if (IsFinal(job.state)) {
      return core::FailedPreconditionError(
          "job_finished", "job " + id + " has already " + std::string(JobStateName(job.state)));
    }
    if (job.state == JobState::kQueued) {
      POSEDB_ASSIGN_OR_RETURN(
          Statement s,
          db->Prepare("UPDATE jobs SET state = 'canceled', finished_ms = ?1, error_json = ?3 "
                      "WHERE id = ?2"));
      s.Bind(1, now_ms).Bind(2, id).Bind(3, ErrorJson("Canceled", "canceled before it ran"));
      POSEDB_RETURN_IF_ERROR(s.Run());
      if (job.type == JobType::kPoses) {
        POSEDB_RETURN_IF_ERROR(SetModelStatus(*db, job.model_id, ModelStatus::kFailed,
                                              ErrorJson("Canceled", "the poses job was canceled"),
                                              now_ms));
      }
    } else {
      POSEDB_ASSIGN_OR_RETURN(Statement s,
                              db->Prepare("UPDATE jobs SET cancel_requested = 1 WHERE id = ?1"));
      POSEDB_RETURN_IF_ERROR(s.Bind(1, id).Run());
    }
    POSEDB_ASSIGN_OR_RETURN(JobRecord now, JobById(*db, id));
    POSEDB_RETURN_IF_ERROR(tx.Commit());
    return now;
  }

  core::Result<int> RequeueExpired(TimestampMs now_ms) override {
    return ReturnLeases("lease_expires_ms < ?1", "", now_ms,
                        "the worker running it stopped renewing its lease");
  }

  core::Result<int> ReleaseLeases(const std::string& owner, TimestampMs now_ms) override {
    return ReturnLeases("lease_owner = ?2", owner, now_ms, "the server shut down while it ran");
  }

  // Drop tests.

  core::Result<DropRunRecord> GetDropRun(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s, db->Prepare(Sql("SELECT ", kDropColumns, " FROM drop_runs WHERE id = ?1")));
    s.Bind(1, id);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("drop test", id);
    DropRunRecord run = ReadDropRun(s);
    POSEDB_ASSIGN_OR_RETURN(
        Statement counts,
        db->Prepare("SELECT pose_index, count, frequency, ci_low, ci_high, probability FROM "
                    "drop_counts WHERE drop_id = ?1 ORDER BY pose_index"));
    counts.Bind(1, id);
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool more, counts.Step());
      if (!more) break;
      run.counts.push_back({static_cast<int>(counts.Int(0)), static_cast<int>(counts.Int(1)),
                            counts.Double(2), counts.Double(3), counts.Double(4),
                            counts.Double(5)});
    }
    return run;
  }

  core::Result<std::vector<DropRunRecord>> ListDropRuns(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s, db->Prepare(Sql("SELECT ", kDropColumns,
                                     " FROM drop_runs WHERE model_id = ?1 ORDER BY created_ms")));
    s.Bind(1, model_id);
    std::vector<DropRunRecord> runs;
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      runs.push_back(ReadDropRun(s));
    }
    return runs;
  }

  // Cameras.

  core::Result<CameraRecord> CreateCamera(const CameraRecord& camera) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s, db->Prepare("INSERT INTO cameras (id, name, calibration_json, created_ms, "
                                 "updated_ms) VALUES (?1, ?2, ?3, ?4, ?4)"));
    s.Bind(1, camera.id).Bind(2, camera.name).Bind(3, camera.calibration_json);
    POSEDB_RETURN_IF_ERROR(s.Bind(4, camera.created_ms).Run());
    return CameraById(*db, camera.id);
  }

  core::Result<CameraRecord> GetCamera(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    return CameraById(*db, id);
  }

  core::Result<std::vector<CameraRecord>> ListCameras() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s, db->Prepare("SELECT id, name, calibration_json, created_ms, updated_ms FROM "
                                 "cameras ORDER BY created_ms, id"));
    std::vector<CameraRecord> cameras;
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      cameras.push_back(ReadCamera(s));
    }
    return cameras;
  }

  core::Result<CameraRecord> UpdateCamera(const CameraRecord& camera) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db->Prepare("UPDATE cameras SET name = ?1, calibration_json = ?2, "
                                        "updated_ms = ?3 WHERE id = ?4"));
    s.Bind(1, camera.name).Bind(2, camera.calibration_json).Bind(3, camera.updated_ms);
    POSEDB_RETURN_IF_ERROR(s.Bind(4, camera.id).Run());
    if (db->Changes() == 0) return NotFound("camera", camera.id);
    return CameraById(*db, camera.id);
  }

  core::Status DeleteCamera(const std::string& id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s, db->Prepare("DELETE FROM cameras WHERE id = ?1"));
    POSEDB_RETURN_IF_ERROR(s.Bind(1, id).Run());
    if (db->Changes() == 0) return NotFound("camera", id);
    return core::OkStatus();
  }

  // Match indexes and camera backgrounds.

  core::Status PutMatchIndex(const MatchIndexRecord& r) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    POSEDB_ASSIGN_OR_RETURN(const bool stored, InsertMatchIndex(*db, r));
    if (!stored) return NotFound("model", r.model_id);
    return tx.Commit();
  }

  core::Result<std::string> GetBlob(const std::string& sha256) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s, db->Prepare("SELECT bytes FROM blobs WHERE sha256 = ?1"));
    s.Bind(1, sha256);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("blob", sha256);
    return s.Blob(0);
  }

  core::Result<MatchIndexRecord> GetMatchIndex(const std::string& model_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare("SELECT format_version, source_sha256, b.bytes, created_ms FROM match_index "
                    "JOIN blobs b ON b.sha256 = features_sha256 WHERE model_id = ?1"));
    s.Bind(1, model_id);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) {
      return core::NotFoundError("match_index", "model " + model_id + " has no stored match index");
    }
    MatchIndexRecord r;
    r.model_id = model_id;
    r.format_version = static_cast<int>(s.Int(0));
    r.source_sha256 = s.Text(1);
    r.features = s.Blob(2);
    r.created_ms = s.Int(3);
    return r;
  }

  core::Status PutCameraBackground(const CameraBackgroundRecord& r) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare("INSERT OR REPLACE INTO camera_backgrounds (camera_id, image, width, height, "
                    "sha256, updated_ms) SELECT ?1, ?2, ?3, ?4, ?5, ?6 WHERE EXISTS (SELECT 1 "
                    "FROM cameras WHERE id = ?1)"));
    s.Bind(1, r.camera_id).BindBlob(2, r.image).Bind(3, r.width).Bind(4, r.height);
    POSEDB_RETURN_IF_ERROR(s.Bind(5, r.sha256).Bind(6, r.updated_ms).Run());
    if (db->Changes() == 0) return NotFound("camera", r.camera_id);
    return core::OkStatus();
  }

  core::Result<CameraBackgroundRecord> GetCameraBackground(const std::string& camera_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db->Prepare("SELECT image, width, height, sha256, updated_ms FROM "
                                        "camera_backgrounds WHERE camera_id = ?1"));
    s.Bind(1, camera_id);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) {
      return core::NotFoundError("background", "camera " + camera_id + " has no background frame");
    }
    CameraBackgroundRecord r;
    r.camera_id = camera_id;
    r.image = s.Blob(0);
    r.width = static_cast<int>(s.Int(1));
    r.height = static_cast<int>(s.Int(2));
    r.sha256 = s.Text(3);
    r.updated_ms = s.Int(4);
    return r;
  }

  core::Status DeleteCameraBackground(const std::string& camera_id) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db->Prepare("DELETE FROM camera_backgrounds WHERE camera_id = ?1"));
    POSEDB_RETURN_IF_ERROR(s.Bind(1, camera_id).Run());
    if (db->Changes() == 0) {
      return core::NotFoundError("background", "camera " + camera_id + " has no background frame");
    }
    return core::OkStatus();
  }

  // API keys.

  core::Status CreateApiKey(const ApiKeyRecord& key) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s, db->Prepare(Sql("INSERT INTO api_keys (", kKeyColumns,
                                                         ") VALUES (?1, ?2, ?3, ?4, ?5, ?6, 0)")));
    s.Bind(1, key.id).Bind(2, key.name).Bind(3, key.role).Bind(4, key.key_sha256);
    return s.Bind(5, key.prefix).Bind(6, key.created_ms).Run();
  }

  core::Result<ApiKeyRecord> FindApiKey(const std::string& key_sha256) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Statement s, db->Prepare(Sql("SELECT ", kKeyColumns,
                                                         " FROM api_keys WHERE key_sha256 = ?1")));
    s.Bind(1, key_sha256);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return core::NotFoundError("api_key", "no such API key");
    return ReadApiKey(s);
  }

  core::Result<std::vector<ApiKeyRecord>> ListApiKeys() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare(Sql("SELECT ", kKeyColumns, " FROM api_keys ORDER BY created_ms, id")));
    std::vector<ApiKeyRecord> keys;
    for (;;) {
      POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      keys.push_back(ReadApiKey(s));
    }
    return keys;
  }

  core::Status RevokeApiKey(const std::string& id, TimestampMs now_ms) override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db->Prepare("UPDATE api_keys SET revoked_ms = ?1 WHERE id = ?2 AND revoked_ms = 0"));
    POSEDB_RETURN_IF_ERROR(s.Bind(1, now_ms).Bind(2, id).Run());
    if (db->Changes() == 0) return NotFound("API key", id);
    return core::OkStatus();
  }

  core::Status Checkpoint() override {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    return db->Execute("PRAGMA wal_checkpoint(TRUNCATE)");
  }

 private:
  // The model's rows go and its unfinished jobs end canceled. `release_reserve`: the disk
  // reserve is released once this transaction holds the write lock, so that no other writer
  // takes the room first.
  core::Status RemoveModel(const std::string& id, bool release_reserve) {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    if (release_reserve) reserve_.Release();
    POSEDB_ASSIGN_OR_RETURN(
        Statement cancel,
        db->Prepare("UPDATE jobs SET state = 'canceled', lease_owner = '', finished_ms = "
                    "(CAST(strftime('%s','now') AS INTEGER) * 1000), error_json = ?2 WHERE "
                    "model_id = ?1 AND state IN ('queued', 'running')"));
    cancel.Bind(1, id).Bind(
        2, ErrorJson("Model deleted", "the model was deleted before the job finished"));
    POSEDB_RETURN_IF_ERROR(cancel.Run());
    POSEDB_ASSIGN_OR_RETURN(Statement remove, db->Prepare("DELETE FROM models WHERE id = ?1"));
    POSEDB_RETURN_IF_ERROR(remove.Bind(1, id).Run());
    if (db->Changes() == 0) return NotFound("model", id);
    return tx.Commit();
  }

  // Hands the database's free pages back to the file system (auto_vacuum is incremental in
  // databases made since issue 19; in older ones this changes nothing and later writes reuse
  // the pages). A few pages a step, each step followed by a checkpoint, so that the WAL,
  // restarting from its beginning after a complete checkpoint, grows little on a full disk.
  // Passive checkpoints: they never wait for readers or hold the write lock; the file shrinks
  // when one has copied everything. Best effort: what is left is freed by later deletes and
  // checkpoints.
  void ReclaimFreePages() {
    auto db = pool_.Acquire();
    if (!db.ok()) return;
    const std::string step =
        "PRAGMA incremental_vacuum(" + std::to_string(kReclaimPagesPerStep) + ")";
    for (int k = 0; k < kMaxReclaimSteps; ++k) {
      const auto free_pages = CountOf(**db, "PRAGMA freelist_count");
      if (!free_pages.ok() || *free_pages == 0) break;
      if (!(*db)->Execute(step).ok()) break;
      // A checkpoint that cannot copy everything yet is no failure: the next step's may.
      (void)(*db)->Execute("PRAGMA wal_checkpoint(PASSIVE)");
    }
    // The WAL file keeps its largest size until emptied; on a full disk that is the room.
    (void)(*db)->CheckpointWithoutWaiting();
  }

  core::Result<ModelRecord> ModelById(Connection& db, const std::string& id) {
    POSEDB_ASSIGN_OR_RETURN(
        Statement s, db.Prepare(Sql("SELECT ", kModelColumns, " FROM models WHERE id = ?1")));
    s.Bind(1, id);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("model", id);
    return ReadModel(s);
  }

  core::Result<JobRecord> JobById(Connection& db, const std::string& id) {
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db.Prepare(Sql("SELECT ", kJobColumns, " FROM jobs WHERE id = ?1")));
    s.Bind(1, id);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("job", id);
    return ReadJob(s);
  }

  core::Result<JobRecord> LatestJobOf(Connection& db, const std::string& model_id, JobType type) {
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db.Prepare(Sql("SELECT ", kJobColumns,
                                           " FROM jobs WHERE model_id = ?1 AND type = ?2 ORDER BY "
                                           "created_ms DESC, id LIMIT 1")));
    s.Bind(1, model_id).Bind(2, JobTypeName(type));
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("job of model", model_id);
    return ReadJob(s);
  }

  core::Result<CameraRecord> CameraById(Connection& db, const std::string& id) {
    POSEDB_ASSIGN_OR_RETURN(
        Statement s, db.Prepare("SELECT id, name, calibration_json, created_ms, updated_ms FROM "
                                "cameras WHERE id = ?1"));
    s.Bind(1, id);
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return NotFound("camera", id);
    return ReadCamera(s);
  }

  core::Result<int> CountOf(Connection& db, const char* sql) {
    POSEDB_ASSIGN_OR_RETURN(Statement s, db.Prepare(sql));
    POSEDB_ASSIGN_OR_RETURN(const bool row, s.Step());
    return row ? static_cast<int>(s.Int(0)) : 0;
  }

  core::Status InsertJob(Connection& db, const JobRecord& j) {
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db.Prepare("INSERT INTO jobs (id, type, model_id, state, max_attempts, params_json, "
                   "created_ms, not_before_ms) VALUES (?1, ?2, ?3, 'queued', ?4, ?5, ?6, 0)"));
    s.Bind(1, j.id).Bind(2, JobTypeName(j.type)).Bind(3, j.model_id).Bind(4, j.max_attempts);
    return s.Bind(5, j.params_json.empty() ? std::string("{}") : j.params_json)
        .Bind(6, j.created_ms)
        .Run();
  }

  core::Status InsertPose(Connection& db, const PoseRecord& p) {
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db.Prepare(Sql("INSERT INTO poses (", kPoseColumns,
                       ") VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, "
                       "?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, "
                       "?29, ?30, ?31)")));
    s.Bind(1, p.model_id).Bind(2, p.index).Bind(3, p.probability);
    for (int k = 0; k < 3; ++k) s.Bind(4 + k, p.normal[k]);
    for (int k = 0; k < 16; ++k) s.Bind(7 + k, p.transform[k]);
    s.Bind(23, p.com_height_mm).Bind(24, p.tilt_deg).Bind(25, p.support_area_mm2);
    s.Bind(26, p.symmetry_class).Bind(27, p.family_size).Bind(28, p.json);
    s.Bind(29, p.probability_quasi_static).Bind(30, p.probability_ci95_lo);
    return s.Bind(31, p.probability_ci95_hi).Run();
  }

  // Stores the bytes once under their SHA-256; nothing is written when they are there already.
  core::Status PutBlob(Connection& db, const std::string& sha256, std::string_view bytes) {
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db.Prepare("INSERT OR IGNORE INTO blobs (sha256, bytes, size_bytes) "
                                       "VALUES (?1, ?2, ?3)"));
    s.Bind(1, sha256).BindBlob(2, bytes).Bind(3, static_cast<std::int64_t>(bytes.size()));
    return s.Run();
  }

  // Replaces the model's match index; false (nothing written) when the model is gone. Runs
  // inside the caller's transaction.
  core::Result<bool> InsertMatchIndex(Connection& db, const MatchIndexRecord& r) {
    POSEDB_ASSIGN_OR_RETURN(Statement model, db.Prepare("SELECT 1 FROM models WHERE id = ?1"));
    model.Bind(1, r.model_id);
    POSEDB_ASSIGN_OR_RETURN(const bool exists, model.Step());
    if (!exists) return false;
    // Deleted first rather than REPLACEd: REPLACE's implicit delete fires no trigger, and the
    // old blob's trigger must see its reference go.
    POSEDB_ASSIGN_OR_RETURN(Statement clear,
                            db.Prepare("DELETE FROM match_index WHERE model_id = ?1"));
    POSEDB_RETURN_IF_ERROR(clear.Bind(1, r.model_id).Run());
    const std::string sha256 = core::Sha256Hex(r.features);
    POSEDB_RETURN_IF_ERROR(PutBlob(db, sha256, r.features));
    POSEDB_ASSIGN_OR_RETURN(
        Statement s, db.Prepare("INSERT INTO match_index (model_id, format_version, source_sha256, "
                                "features_sha256, created_ms) VALUES (?1, ?2, ?3, ?4, ?5)"));
    s.Bind(1, r.model_id).Bind(2, r.format_version).Bind(3, r.source_sha256);
    POSEDB_RETURN_IF_ERROR(s.Bind(4, sha256).Bind(5, r.created_ms).Run());
    return true;
  }

  // The render's sha256 column is its PNG's own hash, whatever the record says.
  core::Status InsertRender(Connection& db, const RenderRecord& r) {
    // Deleted first, as in InsertMatchIndex.
    POSEDB_ASSIGN_OR_RETURN(
        Statement clear,
        db.Prepare("DELETE FROM renders WHERE model_id = ?1 AND pose_index = ?2 AND kind = ?3"));
    POSEDB_RETURN_IF_ERROR(clear.Bind(1, r.model_id).Bind(2, r.pose_index).Bind(3, r.kind).Run());
    const std::string sha256 = core::Sha256Hex(r.png);
    POSEDB_RETURN_IF_ERROR(PutBlob(db, sha256, r.png));
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db.Prepare("INSERT INTO renders (model_id, pose_index, kind, sha256, width, height, "
                   "px_per_mm, origin_u, origin_v) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)"));
    s.Bind(1, r.model_id).Bind(2, r.pose_index).Bind(3, r.kind).Bind(4, sha256);
    s.Bind(5, r.width).Bind(6, r.height).Bind(7, r.px_per_mm);
    return s.Bind(8, r.origin_u).Bind(9, r.origin_v).Run();
  }

  core::Status SetModelStatus(Connection& db, const std::string& id, ModelStatus status,
                              const std::string& error_json, TimestampMs now_ms) {
    POSEDB_ASSIGN_OR_RETURN(
        Statement s, db.Prepare("UPDATE models SET status = ?1, error_json = ?2, updated_ms = ?3 "
                                "WHERE id = ?4"));
    return s.Bind(1, ModelStatusName(status)).Bind(2, error_json).Bind(3, now_ms).Bind(4, id).Run();
  }

  // The fence: the job is running, on this attempt, under this owner.
  core::Result<bool> StillHeld(Connection& db, const Lease& lease) {
    POSEDB_ASSIGN_OR_RETURN(Statement s,
                            db.Prepare("SELECT 1 FROM jobs WHERE id = ?1 AND state = 'running' AND "
                                       "attempts = ?2 AND lease_owner = ?3"));
    s.Bind(1, lease.job.id).Bind(2, lease.attempt).Bind(3, lease.owner);
    return s.Step();
  }

  core::Status FinishJob(Connection& db, const Lease& lease, JobState state,
                         const std::string& result_json, const std::string& error_json,
                         TimestampMs now_ms) {
    POSEDB_ASSIGN_OR_RETURN(
        Statement s,
        db.Prepare("UPDATE jobs SET state = ?1, progress = CASE WHEN ?1 = 'succeeded' THEN 1 "
                   "ELSE progress END, result_json = ?2, error_json = ?3, finished_ms = ?4, "
                   "lease_owner = '', lease_expires_ms = 0 WHERE id = ?5 AND attempts = ?6"));
    s.Bind(1, JobStateName(state)).Bind(2, result_json).Bind(3, error_json).Bind(4, now_ms);
    return s.Bind(5, lease.job.id).Bind(6, lease.attempt).Run();
  }

  // Running jobs matching `where` (?1 = now, ?2 = owner) go back to the queue, or fail when
  // they have used all their attempts.
  core::Result<int> ReturnLeases(const std::string& where, const std::string& owner,
                                 TimestampMs now_ms, const std::string& why) {
    POSEDB_ASSIGN_OR_RETURN(auto db, pool_.Acquire());
    POSEDB_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(*db));
    const std::string error = ErrorJson("Worker lost", why);
    // A lost lease is the server's misfortune, not the job's fault: it fails only when its
    // claims run far past its attempts (a job that kills its server every time).
    const std::string exhausted =
        "(attempts >= max_attempts + " + std::to_string(kMaxLostLeases) + ")";
    POSEDB_ASSIGN_OR_RETURN(
        Statement failed_models,
        db->Prepare("UPDATE models SET status = 'failed', error_json = ?3, updated_ms = ?1 WHERE "
                    "id IN (SELECT model_id FROM jobs WHERE state = 'running' AND type = "
                    "'poses' AND " +
                    exhausted + " AND " + where + ")"));
    failed_models.Bind(1, now_ms).Bind(2, owner).Bind(3, error);
    POSEDB_RETURN_IF_ERROR(failed_models.Run());
    POSEDB_ASSIGN_OR_RETURN(
        Statement requeued_models,
        db->Prepare("UPDATE models SET status = 'queued', updated_ms = ?1 WHERE id IN (SELECT "
                    "model_id FROM jobs WHERE state = 'running' AND type = 'poses' AND NOT " +
                    exhausted + " AND " + where + ")"));
    POSEDB_RETURN_IF_ERROR(requeued_models.Bind(1, now_ms).Bind(2, owner).Run());
    POSEDB_ASSIGN_OR_RETURN(
        Statement jobs,
        db->Prepare("UPDATE jobs SET state = CASE WHEN " + exhausted +
                    " THEN 'failed' ELSE "
                    "'queued' END, finished_ms = CASE WHEN " +
                    exhausted +
                    " THEN ?1 ELSE 0 "
                    "END, error_json = ?3, lease_owner = '', lease_expires_ms = 0 WHERE state = "
                    "'running' AND " +
                    where));
    POSEDB_RETURN_IF_ERROR(jobs.Bind(1, now_ms).Bind(2, owner).Bind(3, error).Run());
    const int count = static_cast<int>(db->Changes());
    POSEDB_RETURN_IF_ERROR(tx.Commit());
    return count;
  }

  // 128 pages of 4 KiB: half a megabyte of WAL a step; 4,096 steps: 2 GiB a delete at most.
  static constexpr int kReclaimPagesPerStep = 128;
  static constexpr int kMaxReclaimSteps = 4096;

  ConnectionPool<Connection> pool_;
  sqlite::DiskReserve reserve_;
};

}  // namespace

int LatestSchemaVersion() { return static_cast<int>(Migrations().size()); }

core::Result<std::unique_ptr<Store>> OpenSqliteStore(const std::string& path,
                                                     const SqliteOptions& options) {
  auto store = std::make_unique<SqliteStore>(path, options);
  POSEDB_RETURN_IF_ERROR(store->Migrate());
  store->RestoreReserve();
  return std::unique_ptr<Store>(std::move(store));
}

}  // namespace posedb::storage
