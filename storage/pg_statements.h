#pragma once

#include <string_view>

// Every SQL statement of the PostgreSQL store, by table, in one place (storage/pg_store.cc
// runs them; storage/pg_schema.cc makes the tables). Each is prepared on a connection by its
// name at its first use. Parameters are $1, $2, ...; each statement's comment lists them.
// Internal to storage/.
namespace posedb::storage::pg {

struct Statement {
  std::string_view name;
  std::string_view sql;
};

#define POSEDB_MODEL_COLUMNS                                                         \
  "id, name, status, format, unit, options_json, sha256, size_bytes, summary_json, " \
  "pose_count, error_json, created_ms, updated_ms, owner_key_id"
#define POSEDB_JOB_COLUMNS                                                                    \
  "id, type, model_id, state, progress, attempts, max_attempts, lease_owner, "                \
  "lease_expires_ms, not_before_ms, cancel_requested, params_json, result_json, error_json, " \
  "created_ms, started_ms, finished_ms, failures"
#define POSEDB_POSE_COLUMNS                                                                  \
  "model_id, idx, probability, normal_x, normal_y, normal_z, t00, t01, t02, t03, t10, t11, " \
  "t12, t13, t20, t21, t22, t23, t30, t31, t32, t33, com_height_mm, tilt_deg, "              \
  "support_area_mm2, symmetry_class, family_size, json, probability_quasi_static, "          \
  "probability_ci_low, probability_ci_high"
#define POSEDB_DROP_COLUMNS                                                           \
  "id, model_id, job_id, drops, type_i, type_ii, tv_distance, seconds, params_json, " \
  "result_json, created_ms"
#define POSEDB_KEY_COLUMNS "id, name, role, key_sha256, prefix, created_ms, revoked_ms"
#define POSEDB_CAMERA_COLUMNS "id, name, calibration_json, created_ms, updated_ms"
// A lost lease fails its job only past kMaxLostLeases (20) claims beyond max_attempts.
#define POSEDB_EXHAUSTED "(j.attempts >= j.max_attempts + 20)"

// Schema version (storage/pg_store.cc Migrate).
inline constexpr Statement kVersionGet{"version_get", "SELECT version FROM schema_version"};
inline constexpr Statement kVersionSet{"version_set", "UPDATE schema_version SET version = $1"};

// blobs. put: sha256, bytes, size_bytes. An upsert that touches an existing row, not DO
// NOTHING: the row lock it takes holds off posedb_release_blob's delete (pg_schema.cc,
// version 2) until this transaction's reference is committed.
inline constexpr Statement kBlobPut{
    "blob_put",
    "INSERT INTO blobs (sha256, bytes, size_bytes) VALUES ($1, $2, $3) ON CONFLICT (sha256) DO "
    "UPDATE SET size_bytes = EXCLUDED.size_bytes"};
inline constexpr Statement kBlobGet{"blob_get", "SELECT bytes FROM blobs WHERE sha256 = $1"};

// models. insert: id, name, format, unit, options_json, sha256, size_bytes, created_ms,
// owner_key_id; nothing when the same content exists (the other is returned).
inline constexpr Statement kModelInsert{
    "model_insert",
    "INSERT INTO models (id, name, status, format, unit, options_json, sha256, size_bytes, "
    "created_ms, updated_ms, owner_key_id) VALUES ($1, $2, 'queued', $3, $4, $5, $6, $7, $8, "
    "$8, $9) ON CONFLICT (sha256, unit, format, md5(options_json)) DO NOTHING RETURNING id"};
// sha256, unit, format, options_json.
inline constexpr Statement kModelByContent{
    "model_by_content", "SELECT " POSEDB_MODEL_COLUMNS
                        " FROM models WHERE sha256 = $1 AND unit = $2 AND format = $3 AND "
                        "md5(options_json) = md5($4::text) AND options_json = $4::text"};
inline constexpr Statement kModelById{"model_by_id",
                                      "SELECT " POSEDB_MODEL_COLUMNS " FROM models WHERE id = $1"};
// limit, offset.
inline constexpr Statement kModelsPage{
    "models_page",
    "SELECT " POSEDB_MODEL_COLUMNS " FROM models ORDER BY created_ms DESC, id LIMIT $1 OFFSET $2"};
inline constexpr Statement kModelsCount{"models_count", "SELECT COUNT(*) FROM models"};
inline constexpr Statement kModelOriginal{
    "model_original",
    "SELECT b.bytes FROM models m JOIN blobs b ON b.sha256 = m.sha256 WHERE m.id = $1"};
inline constexpr Statement kModelDelete{"model_delete", "DELETE FROM models WHERE id = $1"};
// status, error_json, updated_ms, id.
inline constexpr Statement kModelSetStatus{
    "model_set_status",
    "UPDATE models SET status = $1, error_json = $2, updated_ms = $3 WHERE id = $4"};
// summary_json, pose_count, updated_ms, id.
inline constexpr Statement kModelReady{
    "model_ready",
    "UPDATE models SET status = 'ready', summary_json = $1, pose_count = $2, error_json = '', "
    "updated_ms = $3 WHERE id = $4"};

// poses. insert: the 31 columns of POSEDB_POSE_COLUMNS.
inline constexpr Statement kPoseInsert{
    "pose_insert",
    "INSERT INTO poses (" POSEDB_POSE_COLUMNS
    ") VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16, $17, $18, "
    "$19, $20, $21, $22, $23, $24, $25, $26, $27, $28, $29, $30, $31)"};
inline constexpr Statement kPosesOfModel{
    "poses_of_model", "SELECT " POSEDB_POSE_COLUMNS " FROM poses WHERE model_id = $1 ORDER BY idx"};
inline constexpr Statement kPoseGet{
    "pose_get", "SELECT " POSEDB_POSE_COLUMNS " FROM poses WHERE model_id = $1 AND idx = $2"};
inline constexpr Statement kPosesDelete{"poses_delete", "DELETE FROM poses WHERE model_id = $1"};

// renders. upsert: model_id, pose_index, kind, sha256 (of a blob put before), width, height,
// px_per_mm, origin_u, origin_v.
inline constexpr Statement kRenderUpsert{
    "render_upsert",
    "INSERT INTO renders (model_id, pose_index, kind, sha256, width, height, px_per_mm, "
    "origin_u, origin_v) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9) ON CONFLICT "
    "(model_id, pose_index, kind) DO UPDATE SET sha256 = EXCLUDED.sha256, "
    "width = EXCLUDED.width, height = EXCLUDED.height, px_per_mm = EXCLUDED.px_per_mm, "
    "origin_u = EXCLUDED.origin_u, origin_v = EXCLUDED.origin_v"};
// model_id, pose_index, kind.
inline constexpr Statement kRenderGet{
    "render_get",
    "SELECT b.bytes, r.sha256, width, height, px_per_mm, origin_u, origin_v FROM renders r "
    "JOIN blobs b ON b.sha256 = r.sha256 WHERE model_id = $1 AND pose_index = $2 AND kind = $3"};
inline constexpr Statement kRendersOfModel{
    "renders_of_model",
    "SELECT pose_index, kind, sha256, width, height, px_per_mm, origin_u, origin_v FROM renders "
    "WHERE model_id = $1 ORDER BY pose_index, kind"};
inline constexpr Statement kRendersDelete{"renders_delete",
                                          "DELETE FROM renders WHERE model_id = $1"};

// match_index. upsert: model_id, format_version, source_sha256, features_sha256 (of a blob
// put before), created_ms; no row when the model is gone.
inline constexpr Statement kMatchIndexUpsert{
    "match_index_upsert",
    "INSERT INTO match_index (model_id, format_version, source_sha256, features_sha256, "
    "created_ms) SELECT $1::text, $2::bigint, $3::text, $4::text, $5::bigint WHERE EXISTS "
    "(SELECT 1 FROM models WHERE id = $1::text) ON CONFLICT (model_id) DO UPDATE SET "
    "format_version = EXCLUDED.format_version, source_sha256 = EXCLUDED.source_sha256, "
    "features_sha256 = EXCLUDED.features_sha256, created_ms = EXCLUDED.created_ms"};
inline constexpr Statement kMatchIndexGet{
    "match_index_get",
    "SELECT format_version, source_sha256, b.bytes, created_ms FROM match_index JOIN blobs b ON "
    "b.sha256 = features_sha256 WHERE model_id = $1"};
inline constexpr Statement kMatchIndexDelete{"match_index_delete",
                                             "DELETE FROM match_index WHERE model_id = $1"};

// jobs. insert: id, type, model_id, max_attempts, params_json, created_ms.
inline constexpr Statement kJobInsert{
    "job_insert",
    "INSERT INTO jobs (id, type, model_id, state, max_attempts, params_json, created_ms, "
    "not_before_ms) VALUES ($1, $2, $3, 'queued', $4, $5, $6, 0)"};
inline constexpr Statement kJobById{"job_by_id",
                                    "SELECT " POSEDB_JOB_COLUMNS " FROM jobs WHERE id = $1"};
// The job row locked until the transaction ends (CancelJob decides on its state).
inline constexpr Statement kJobByIdForUpdate{
    "job_by_id_for_update", "SELECT " POSEDB_JOB_COLUMNS " FROM jobs WHERE id = $1 FOR UPDATE"};
// limit, offset, model_id ('' for every model).
inline constexpr Statement kJobsPage{
    "jobs_page", "SELECT " POSEDB_JOB_COLUMNS
                 " FROM jobs WHERE ($3 = '' OR model_id = $3) ORDER BY created_ms DESC, id "
                 "LIMIT $1 OFFSET $2"};
inline constexpr Statement kJobsByState{"jobs_by_state",
                                        "SELECT state, COUNT(*) FROM jobs GROUP BY state"};
// model_id, type.
inline constexpr Statement kJobLatestOfModel{
    "job_latest_of_model", "SELECT " POSEDB_JOB_COLUMNS
                           " FROM jobs WHERE model_id = $1 AND type = $2 ORDER BY created_ms "
                           "DESC, id LIMIT 1"};
// The claim: owner, now_ms, lease_ms. The oldest runnable queued job, skipping rows another
// claimer (or a canceler) holds locked, taken in the same statement.
inline constexpr Statement kJobClaim{
    "job_claim",
    "UPDATE jobs SET state = 'running', attempts = attempts + 1, lease_owner = $1, "
    "lease_expires_ms = $2::bigint + $3::bigint, progress = 0, started_ms = CASE WHEN "
    "started_ms = 0 THEN $2::bigint ELSE started_ms END WHERE id = (SELECT id FROM jobs WHERE "
    "state = 'queued' AND not_before_ms <= $2::bigint ORDER BY created_ms, id LIMIT 1 FOR UPDATE "
    "SKIP LOCKED) RETURNING " POSEDB_JOB_COLUMNS};
// expires_ms, progress, id, attempt, owner.
inline constexpr Statement kJobRenew{
    "job_renew",
    "UPDATE jobs SET lease_expires_ms = $1, progress = GREATEST(progress, $2) WHERE id = $3 AND "
    "state = 'running' AND attempts = $4 AND lease_owner = $5 RETURNING cancel_requested"};
// The fence: id, attempt, owner. Locks the job row until the completing transaction ends, so
// that no rescuer or canceler changes it between this check and the writes after it.
inline constexpr Statement kJobHeld{
    "job_held",
    "SELECT 1 FROM jobs WHERE id = $1 AND state = 'running' AND attempts = $2 AND lease_owner = "
    "$3 FOR UPDATE"};
inline constexpr Statement kJobCountFailure{
    "job_count_failure",
    "UPDATE jobs SET failures = failures + 1 WHERE id = $1 RETURNING failures"};
// not_before_ms, error_json, id.
inline constexpr Statement kJobRetry{
    "job_retry",
    "UPDATE jobs SET state = 'queued', lease_owner = '', lease_expires_ms = 0, not_before_ms = "
    "$1, error_json = $2 WHERE id = $3"};
// state, result_json, error_json, finished_ms, id, attempt.
inline constexpr Statement kJobFinish{
    "job_finish",
    "UPDATE jobs SET state = $1, progress = CASE WHEN $1 = 'succeeded' THEN 1 ELSE progress END, "
    "result_json = $2, error_json = $3, finished_ms = $4, lease_owner = '', lease_expires_ms = 0 "
    "WHERE id = $5 AND attempts = $6"};
// finished_ms, id, error_json.
inline constexpr Statement kJobCancelQueued{
    "job_cancel_queued",
    "UPDATE jobs SET state = 'canceled', finished_ms = $1, error_json = $3 WHERE id = $2"};
inline constexpr Statement kJobCancelRequest{
    "job_cancel_request", "UPDATE jobs SET cancel_requested = true WHERE id = $1"};
// model_id, error_json: the model's unfinished jobs end canceled (DeleteModel).
inline constexpr Statement kJobsCancelOfModel{
    "jobs_cancel_of_model",
    "UPDATE jobs SET state = 'canceled', lease_owner = '', finished_ms = (extract(epoch FROM "
    "clock_timestamp()) * 1000)::bigint, error_json = $2 WHERE model_id = $1 AND state IN "
    "('queued', 'running')"};

// The rescuer: running jobs whose lease ran out go back to the queue, or fail past their
// claims, and their models with them; returns how many. now_ms, error_json. The rows are
// locked in id order (skipping those a completing worker holds: it decides them), and the
// guard is inside the UPDATE's own WHERE, so that a job completed meanwhile is left alone.
#define POSEDB_RETURN_LEASES(where)                                                            \
  "WITH lost AS (SELECT id FROM jobs WHERE state = 'running' AND " where                       \
  " ORDER BY id FOR UPDATE SKIP LOCKED), returned AS (UPDATE jobs j SET state = CASE "         \
  "WHEN " POSEDB_EXHAUSTED                                                                     \
  " THEN 'failed' ELSE 'queued' END, finished_ms = CASE WHEN " POSEDB_EXHAUSTED                \
  " THEN $1::bigint ELSE 0 END, error_json = $2, lease_owner = '', "                           \
  "lease_expires_ms = 0 FROM lost WHERE j.id = lost.id AND j.state = 'running' AND j." where   \
  " RETURNING j.model_id, j.type, j.state), models_returned AS (UPDATE models m SET status = " \
  "CASE WHEN r.state = 'failed' THEN 'failed' ELSE 'queued' END, error_json = CASE WHEN "      \
  "r.state = 'failed' THEN $2 ELSE m.error_json END, updated_ms = $1::bigint FROM returned r " \
  "WHERE m.id = r.model_id AND r.type = 'poses' RETURNING 1) SELECT COUNT(*) FROM returned"
inline constexpr Statement kJobsRequeueExpired{
    "jobs_requeue_expired", POSEDB_RETURN_LEASES("lease_expires_ms < $1::bigint")};
// now_ms, error_json, owner.
inline constexpr Statement kJobsReleaseOwner{"jobs_release_owner",
                                             POSEDB_RETURN_LEASES("lease_owner = $3")};

// drop_runs and drop_counts. insert: the 11 columns of POSEDB_DROP_COLUMNS.
inline constexpr Statement kDropInsert{"drop_insert",
                                       "INSERT INTO drop_runs (" POSEDB_DROP_COLUMNS
                                       ") VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11)"};
// drop_id, pose_index, count, frequency, ci_low, ci_high, probability.
inline constexpr Statement kDropCountInsert{
    "drop_count_insert",
    "INSERT INTO drop_counts (drop_id, pose_index, count, frequency, ci_low, ci_high, "
    "probability) VALUES ($1, $2, $3, $4, $5, $6, $7)"};
inline constexpr Statement kDropById{"drop_by_id",
                                     "SELECT " POSEDB_DROP_COLUMNS " FROM drop_runs WHERE id = $1"};
inline constexpr Statement kDropCounts{
    "drop_counts",
    "SELECT pose_index, count, frequency, ci_low, ci_high, probability FROM drop_counts WHERE "
    "drop_id = $1 ORDER BY pose_index"};
inline constexpr Statement kDropsOfModel{"drops_of_model",
                                         "SELECT " POSEDB_DROP_COLUMNS
                                         " FROM drop_runs WHERE model_id = $1 ORDER BY created_ms"};

// cameras. insert: id, name, calibration_json, created_ms.
inline constexpr Statement kCameraInsert{
    "camera_insert", "INSERT INTO cameras (" POSEDB_CAMERA_COLUMNS ") VALUES ($1, $2, $3, $4, $4)"};
inline constexpr Statement kCameraById{
    "camera_by_id", "SELECT " POSEDB_CAMERA_COLUMNS " FROM cameras WHERE id = $1"};
inline constexpr Statement kCamerasList{
    "cameras_list", "SELECT " POSEDB_CAMERA_COLUMNS " FROM cameras ORDER BY created_ms, id"};
// name, calibration_json, updated_ms, id.
inline constexpr Statement kCameraUpdate{
    "camera_update",
    "UPDATE cameras SET name = $1, calibration_json = $2, updated_ms = $3 WHERE id = $4"};
inline constexpr Statement kCameraDelete{"camera_delete", "DELETE FROM cameras WHERE id = $1"};

// camera_backgrounds. upsert: camera_id, image, width, height, sha256, updated_ms; no row
// when the camera is gone.
inline constexpr Statement kBackgroundUpsert{
    "background_upsert",
    "INSERT INTO camera_backgrounds (camera_id, image, width, height, sha256, updated_ms) "
    "SELECT $1::text, $2::bytea, $3::bigint, $4::bigint, $5::text, $6::bigint WHERE EXISTS "
    "(SELECT 1 FROM cameras WHERE id = $1::text) ON CONFLICT (camera_id) DO UPDATE SET image = "
    "EXCLUDED.image, width = EXCLUDED.width, height = EXCLUDED.height, sha256 = "
    "EXCLUDED.sha256, updated_ms = EXCLUDED.updated_ms"};
inline constexpr Statement kBackgroundGet{
    "background_get",
    "SELECT image, width, height, sha256, updated_ms FROM camera_backgrounds WHERE camera_id = "
    "$1"};
inline constexpr Statement kBackgroundDelete{"background_delete",
                                             "DELETE FROM camera_backgrounds WHERE camera_id = $1"};

// api_keys. insert: id, name, role, key_sha256, prefix, created_ms.
inline constexpr Statement kKeyInsert{"key_insert", "INSERT INTO api_keys (" POSEDB_KEY_COLUMNS
                                                    ") VALUES ($1, $2, $3, $4, $5, $6, 0)"};
inline constexpr Statement kKeyBySha256{
    "key_by_sha256", "SELECT " POSEDB_KEY_COLUMNS " FROM api_keys WHERE key_sha256 = $1"};
inline constexpr Statement kKeysList{
    "keys_list", "SELECT " POSEDB_KEY_COLUMNS " FROM api_keys ORDER BY created_ms, id"};
// revoked_ms, id.
inline constexpr Statement kKeyRevoke{
    "key_revoke", "UPDATE api_keys SET revoked_ms = $1 WHERE id = $2 AND revoked_ms = 0"};

// Change notices to the other processes on this schema (Store::FollowChanges), delivered when
// the transaction commits. payload: "<store instance> <m|c> <model or camera id>".
inline constexpr Statement kNotifyChange{"notify_change",
                                         "SELECT pg_notify('posedb:' || current_schema(), $1)"};
inline constexpr Statement kCurrentSchema{"current_schema", "SELECT current_schema()::text"};
// Wake-ups of the idle workers on this schema (Store::FollowQueue): a job was queued or handed
// back. No payload: every notice means "look at the queue".
inline constexpr Statement kNotifyQueue{"notify_queue",
                                        "SELECT pg_notify('posedb.jobs:' || current_schema(), '')"};
// The maintenance leadership of this schema (Store::LeadMaintenance): a session advisory lock,
// which the server releases when the holder's connection ends. Taken once per session (a
// second take would stack); the holder then only checks that its connection lives.
inline constexpr Statement kMaintenanceTryLock{
    "maintenance_try_lock",
    "SELECT pg_try_advisory_lock(hashtext('posedb.maintenance:' || current_schema()))"};
inline constexpr Statement kPing{"ping", "SELECT 1"};

#undef POSEDB_RETURN_LEASES
#undef POSEDB_EXHAUSTED
#undef POSEDB_CAMERA_COLUMNS
#undef POSEDB_KEY_COLUMNS
#undef POSEDB_DROP_COLUMNS
#undef POSEDB_POSE_COLUMNS
#undef POSEDB_JOB_COLUMNS
#undef POSEDB_MODEL_COLUMNS

}  // namespace posedb::storage::pg
