#include "storage/pg_schema.h"

namespace posedb::storage {

const std::vector<std::string_view>& PgMigrations() {
  static const std::vector<std::string_view> migrations = {
      // 1: every table of SQLite's schema version 5, in PostgreSQL's types: BIGINT for
      // integers and timestamps (ms), DOUBLE PRECISION for reals, BYTEA for blobs.
      R"sql(
CREATE TABLE models (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  status TEXT NOT NULL,
  format TEXT NOT NULL,
  unit TEXT NOT NULL,
  options_json TEXT NOT NULL,
  sha256 TEXT NOT NULL,
  size_bytes BIGINT NOT NULL,
  original BYTEA NOT NULL,
  summary_json TEXT NOT NULL DEFAULT '',
  pose_count BIGINT NOT NULL DEFAULT 0,
  error_json TEXT NOT NULL DEFAULT '',
  created_ms BIGINT NOT NULL,
  updated_ms BIGINT NOT NULL,
  owner_key_id TEXT NOT NULL DEFAULT ''
);
-- One model per bytes and options; the options by their hash, so that long ones fit a
-- B-tree entry.
CREATE UNIQUE INDEX models_content ON models (sha256, unit, format, md5(options_json));
CREATE INDEX models_created ON models (created_ms DESC, id);

CREATE TABLE poses (
  model_id TEXT NOT NULL REFERENCES models (id) ON DELETE CASCADE,
  idx BIGINT NOT NULL,
  probability DOUBLE PRECISION NOT NULL,
  normal_x DOUBLE PRECISION NOT NULL,
  normal_y DOUBLE PRECISION NOT NULL,
  normal_z DOUBLE PRECISION NOT NULL,
  t00 DOUBLE PRECISION NOT NULL, t01 DOUBLE PRECISION NOT NULL,
  t02 DOUBLE PRECISION NOT NULL, t03 DOUBLE PRECISION NOT NULL,
  t10 DOUBLE PRECISION NOT NULL, t11 DOUBLE PRECISION NOT NULL,
  t12 DOUBLE PRECISION NOT NULL, t13 DOUBLE PRECISION NOT NULL,
  t20 DOUBLE PRECISION NOT NULL, t21 DOUBLE PRECISION NOT NULL,
  t22 DOUBLE PRECISION NOT NULL, t23 DOUBLE PRECISION NOT NULL,
  t30 DOUBLE PRECISION NOT NULL, t31 DOUBLE PRECISION NOT NULL,
  t32 DOUBLE PRECISION NOT NULL, t33 DOUBLE PRECISION NOT NULL,
  com_height_mm DOUBLE PRECISION NOT NULL,
  tilt_deg DOUBLE PRECISION NOT NULL,
  support_area_mm2 DOUBLE PRECISION NOT NULL,
  symmetry_class BIGINT NOT NULL,
  family_size BIGINT NOT NULL,
  json TEXT NOT NULL,
  probability_quasi_static DOUBLE PRECISION NOT NULL DEFAULT 0,
  probability_ci_low DOUBLE PRECISION NOT NULL DEFAULT 0,
  probability_ci_high DOUBLE PRECISION NOT NULL DEFAULT 0,
  PRIMARY KEY (model_id, idx)
);

CREATE TABLE renders (
  model_id TEXT NOT NULL REFERENCES models (id) ON DELETE CASCADE,
  pose_index BIGINT NOT NULL,
  kind TEXT NOT NULL,
  png BYTEA NOT NULL,
  sha256 TEXT NOT NULL,
  width BIGINT NOT NULL,
  height BIGINT NOT NULL,
  px_per_mm DOUBLE PRECISION NOT NULL,
  origin_u DOUBLE PRECISION NOT NULL,
  origin_v DOUBLE PRECISION NOT NULL,
  PRIMARY KEY (model_id, pose_index, kind)
);
-- PNGs are compressed already: stored out of line without a second try at compressing.
ALTER TABLE renders ALTER COLUMN png SET STORAGE EXTERNAL;

CREATE TABLE jobs (
  id TEXT PRIMARY KEY,
  type TEXT NOT NULL,
  model_id TEXT REFERENCES models (id) ON DELETE SET NULL,
  state TEXT NOT NULL,
  progress DOUBLE PRECISION NOT NULL DEFAULT 0,
  attempts BIGINT NOT NULL DEFAULT 0,
  max_attempts BIGINT NOT NULL,
  lease_owner TEXT NOT NULL DEFAULT '',
  lease_expires_ms BIGINT NOT NULL DEFAULT 0,
  not_before_ms BIGINT NOT NULL DEFAULT 0,
  cancel_requested BOOLEAN NOT NULL DEFAULT false,
  params_json TEXT NOT NULL DEFAULT '{}',
  result_json TEXT NOT NULL DEFAULT '',
  error_json TEXT NOT NULL DEFAULT '',
  created_ms BIGINT NOT NULL,
  started_ms BIGINT NOT NULL DEFAULT 0,
  finished_ms BIGINT NOT NULL DEFAULT 0,
  failures BIGINT NOT NULL DEFAULT 0
);
-- The claim's index: queued jobs only, in claim order, so that claims stay fast behind any
-- number of finished jobs. The rescuer's: running jobs by lease expiry.
CREATE INDEX jobs_queued ON jobs (created_ms, id) WHERE state = 'queued';
CREATE INDEX jobs_running ON jobs (lease_expires_ms) WHERE state = 'running';
CREATE INDEX jobs_model ON jobs (model_id);
CREATE INDEX jobs_created ON jobs (created_ms DESC, id);

CREATE TABLE drop_runs (
  id TEXT PRIMARY KEY,
  model_id TEXT NOT NULL REFERENCES models (id) ON DELETE CASCADE,
  job_id TEXT NOT NULL,
  drops BIGINT NOT NULL,
  type_i BIGINT NOT NULL,
  type_ii BIGINT NOT NULL,
  tv_distance DOUBLE PRECISION NOT NULL,
  seconds DOUBLE PRECISION NOT NULL,
  params_json TEXT NOT NULL,
  result_json TEXT NOT NULL,
  created_ms BIGINT NOT NULL
);
CREATE INDEX drop_runs_model ON drop_runs (model_id, created_ms);

CREATE TABLE drop_counts (
  drop_id TEXT NOT NULL REFERENCES drop_runs (id) ON DELETE CASCADE,
  pose_index BIGINT NOT NULL,
  count BIGINT NOT NULL,
  frequency DOUBLE PRECISION NOT NULL,
  ci_low DOUBLE PRECISION NOT NULL,
  ci_high DOUBLE PRECISION NOT NULL,
  probability DOUBLE PRECISION NOT NULL,
  PRIMARY KEY (drop_id, pose_index)
);

CREATE TABLE cameras (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  calibration_json TEXT NOT NULL,
  created_ms BIGINT NOT NULL,
  updated_ms BIGINT NOT NULL
);

CREATE TABLE match_index (
  model_id TEXT PRIMARY KEY REFERENCES models (id) ON DELETE CASCADE,
  format_version BIGINT NOT NULL,
  source_sha256 TEXT NOT NULL,
  features BYTEA NOT NULL,
  created_ms BIGINT NOT NULL
);

CREATE TABLE camera_backgrounds (
  camera_id TEXT PRIMARY KEY REFERENCES cameras (id) ON DELETE CASCADE,
  image BYTEA NOT NULL,
  width BIGINT NOT NULL,
  height BIGINT NOT NULL,
  sha256 TEXT NOT NULL,
  updated_ms BIGINT NOT NULL
);

CREATE TABLE api_keys (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  role TEXT NOT NULL,
  key_sha256 TEXT NOT NULL UNIQUE,
  prefix TEXT NOT NULL,
  created_ms BIGINT NOT NULL,
  revoked_ms BIGINT NOT NULL DEFAULT 0
);
)sql",
      // 2: uploads, PNGs and match indexes move into one content-addressed table, keyed by
      // the SHA-256 of their bytes, so that identical content is stored once; rows refer to
      // it by hash, under foreign keys. A blob goes when its last reference does
      // (posedb_release_blob). The race of that check against a writer that refers to the
      // blob anew is closed by the writer's upsert, which locks the blob row until it commits
      // (pg_statements.h kBlobPut): the delete waits for it, and its foreign-key check then
      // sees the new reference, fails, and the blob stays.
      R"sql(
CREATE TABLE blobs (
  sha256 TEXT PRIMARY KEY,
  bytes BYTEA NOT NULL,
  size_bytes BIGINT NOT NULL
);
UPDATE models SET sha256 = encode(sha256(original), 'hex');
INSERT INTO blobs (sha256, bytes, size_bytes)
  SELECT sha256, original, length(original) FROM models ON CONFLICT DO NOTHING;
UPDATE renders SET sha256 = encode(sha256(png), 'hex');
INSERT INTO blobs (sha256, bytes, size_bytes)
  SELECT sha256, png, length(png) FROM renders ON CONFLICT DO NOTHING;
ALTER TABLE match_index ADD COLUMN features_sha256 TEXT NOT NULL DEFAULT '';
UPDATE match_index SET features_sha256 = encode(sha256(features), 'hex');
INSERT INTO blobs (sha256, bytes, size_bytes)
  SELECT features_sha256, features, length(features) FROM match_index ON CONFLICT DO NOTHING;
ALTER TABLE models DROP COLUMN original;
ALTER TABLE renders DROP COLUMN png;
ALTER TABLE match_index DROP COLUMN features;
ALTER TABLE match_index ALTER COLUMN features_sha256 DROP DEFAULT;
ALTER TABLE models ADD FOREIGN KEY (sha256) REFERENCES blobs (sha256);
ALTER TABLE renders ADD FOREIGN KEY (sha256) REFERENCES blobs (sha256);
ALTER TABLE match_index ADD FOREIGN KEY (features_sha256) REFERENCES blobs (sha256);
CREATE INDEX renders_sha256 ON renders (sha256);
CREATE INDEX match_index_sha256 ON match_index (features_sha256);

-- After a row that referred to a blob is deleted or points elsewhere: the blob goes unless
-- something else refers to it. TG_ARGV[0] names the row's hash column.
CREATE FUNCTION posedb_release_blob() RETURNS trigger LANGUAGE plpgsql AS $$
DECLARE
  released TEXT := to_jsonb(OLD) ->> TG_ARGV[0];
BEGIN
  IF TG_OP = 'UPDATE' AND released = to_jsonb(NEW) ->> TG_ARGV[0] THEN
    RETURN NULL;
  END IF;
  BEGIN
    DELETE FROM blobs WHERE sha256 = released
      AND NOT EXISTS (SELECT 1 FROM models WHERE sha256 = released)
      AND NOT EXISTS (SELECT 1 FROM renders WHERE sha256 = released)
      AND NOT EXISTS (SELECT 1 FROM match_index WHERE features_sha256 = released);
  EXCEPTION WHEN foreign_key_violation THEN
    NULL;  -- a concurrent transaction referred to it meanwhile: it stays
  END;
  RETURN NULL;
END $$;
CREATE TRIGGER models_release_blob AFTER DELETE OR UPDATE OF sha256 ON models
  FOR EACH ROW EXECUTE FUNCTION posedb_release_blob('sha256');
CREATE TRIGGER renders_release_blob AFTER DELETE OR UPDATE OF sha256 ON renders
  FOR EACH ROW EXECUTE FUNCTION posedb_release_blob('sha256');
CREATE TRIGGER match_index_release_blob AFTER DELETE OR UPDATE OF features_sha256 ON match_index
  FOR EACH ROW EXECUTE FUNCTION posedb_release_blob('features_sha256');
)sql",
  };
  return migrations;
}

}  // namespace posedb::storage
