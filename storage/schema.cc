#include "storage/schema.h"

namespace posedb::storage {

const std::vector<std::string_view>& Migrations() {
  static const std::vector<std::string_view> migrations = {
      // 1: models, poses, renders, jobs, drop runs, cameras.
      R"sql(
CREATE TABLE models (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  status TEXT NOT NULL,
  format TEXT NOT NULL,
  unit TEXT NOT NULL,
  options_json TEXT NOT NULL,
  sha256 TEXT NOT NULL,
  size_bytes INTEGER NOT NULL,
  original BLOB NOT NULL,
  summary_json TEXT NOT NULL DEFAULT '',
  pose_count INTEGER NOT NULL DEFAULT 0,
  error_json TEXT NOT NULL DEFAULT '',
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL,
  UNIQUE (sha256, unit, format, options_json)
);
CREATE INDEX models_created ON models (created_ms DESC, id);

CREATE TABLE poses (
  model_id TEXT NOT NULL REFERENCES models (id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  probability REAL NOT NULL,
  normal_x REAL NOT NULL, normal_y REAL NOT NULL, normal_z REAL NOT NULL,
  t00 REAL NOT NULL, t01 REAL NOT NULL, t02 REAL NOT NULL, t03 REAL NOT NULL,
  t10 REAL NOT NULL, t11 REAL NOT NULL, t12 REAL NOT NULL, t13 REAL NOT NULL,
  t20 REAL NOT NULL, t21 REAL NOT NULL, t22 REAL NOT NULL, t23 REAL NOT NULL,
  t30 REAL NOT NULL, t31 REAL NOT NULL, t32 REAL NOT NULL, t33 REAL NOT NULL,
  com_height_mm REAL NOT NULL,
  tilt_deg REAL NOT NULL,
  support_area_mm2 REAL NOT NULL,
  symmetry_class INTEGER NOT NULL,
  family_size INTEGER NOT NULL,
  json TEXT NOT NULL,
  PRIMARY KEY (model_id, idx)
) WITHOUT ROWID;

CREATE TABLE renders (
  model_id TEXT NOT NULL REFERENCES models (id) ON DELETE CASCADE,
  pose_index INTEGER NOT NULL,
  kind TEXT NOT NULL,
  png BLOB NOT NULL,
  sha256 TEXT NOT NULL,
  width INTEGER NOT NULL,
  height INTEGER NOT NULL,
  px_per_mm REAL NOT NULL,
  origin_u REAL NOT NULL,
  origin_v REAL NOT NULL,
  PRIMARY KEY (model_id, pose_index, kind)
);

CREATE TABLE jobs (
  id TEXT PRIMARY KEY,
  type TEXT NOT NULL,
  model_id TEXT REFERENCES models (id) ON DELETE SET NULL,
  state TEXT NOT NULL,
  progress REAL NOT NULL DEFAULT 0,
  attempts INTEGER NOT NULL DEFAULT 0,
  max_attempts INTEGER NOT NULL,
  lease_owner TEXT NOT NULL DEFAULT '',
  lease_expires_ms INTEGER NOT NULL DEFAULT 0,
  not_before_ms INTEGER NOT NULL DEFAULT 0,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  params_json TEXT NOT NULL DEFAULT '{}',
  result_json TEXT NOT NULL DEFAULT '',
  error_json TEXT NOT NULL DEFAULT '',
  created_ms INTEGER NOT NULL,
  started_ms INTEGER NOT NULL DEFAULT 0,
  finished_ms INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX jobs_runnable ON jobs (state, not_before_ms, created_ms);
CREATE INDEX jobs_model ON jobs (model_id);
CREATE INDEX jobs_created ON jobs (created_ms DESC, id);

CREATE TABLE drop_runs (
  id TEXT PRIMARY KEY,
  model_id TEXT NOT NULL REFERENCES models (id) ON DELETE CASCADE,
  job_id TEXT NOT NULL,
  drops INTEGER NOT NULL,
  type_i INTEGER NOT NULL,
  type_ii INTEGER NOT NULL,
  tv_distance REAL NOT NULL,
  seconds REAL NOT NULL,
  params_json TEXT NOT NULL,
  result_json TEXT NOT NULL,
  created_ms INTEGER NOT NULL
);
CREATE INDEX drop_runs_model ON drop_runs (model_id, created_ms);

CREATE TABLE drop_counts (
  drop_id TEXT NOT NULL REFERENCES drop_runs (id) ON DELETE CASCADE,
  pose_index INTEGER NOT NULL,
  count INTEGER NOT NULL,
  frequency REAL NOT NULL,
  ci_low REAL NOT NULL,
  ci_high REAL NOT NULL,
  probability REAL NOT NULL,
  PRIMARY KEY (drop_id, pose_index)
) WITHOUT ROWID;

CREATE TABLE cameras (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  calibration_json TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL
);
)sql",
      // 2: failed attempts counted apart from claims, so a server killed mid-job (its lease
      // running out) does not use up the job's attempts the way a failing job does.
      R"sql(
ALTER TABLE jobs ADD COLUMN failures INTEGER NOT NULL DEFAULT 0;
)sql",
      // 3: the match index of each model (vision/pose_index.h, serialized), and an optional
      // background frame per camera (the empty table, for segmentation by difference).
      R"sql(
CREATE TABLE match_index (
  model_id TEXT PRIMARY KEY REFERENCES models (id) ON DELETE CASCADE,
  format_version INTEGER NOT NULL,
  source_sha256 TEXT NOT NULL,
  features BLOB NOT NULL,
  created_ms INTEGER NOT NULL
) WITHOUT ROWID;

CREATE TABLE camera_backgrounds (
  camera_id TEXT PRIMARY KEY REFERENCES cameras (id) ON DELETE CASCADE,
  image BLOB NOT NULL,
  width INTEGER NOT NULL,
  height INTEGER NOT NULL,
  sha256 TEXT NOT NULL,
  updated_ms INTEGER NOT NULL
) WITHOUT ROWID;
)sql",
      // 4: API keys (only their SHA-256 is kept) and who uploaded each model.
      R"sql(
CREATE TABLE api_keys (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  role TEXT NOT NULL,
  key_sha256 TEXT NOT NULL UNIQUE,
  prefix TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  revoked_ms INTEGER NOT NULL DEFAULT 0
);
ALTER TABLE models ADD COLUMN owner_key_id TEXT NOT NULL DEFAULT '';
)sql",
      // 5: a pose's probability is the landing estimate under the model's protocol; the
      // quasi-static capture region and the estimate's 95% interval are kept beside it. Poses
      // stored before were quasi-static: their interval is the point itself.
      R"sql(
ALTER TABLE poses ADD COLUMN probability_quasi_static REAL NOT NULL DEFAULT 0;
ALTER TABLE poses ADD COLUMN probability_ci_low REAL NOT NULL DEFAULT 0;
ALTER TABLE poses ADD COLUMN probability_ci_high REAL NOT NULL DEFAULT 0;
UPDATE poses SET probability_quasi_static = probability, probability_ci_low = probability,
  probability_ci_high = probability;
)sql",
  };
  return migrations;
}

}  // namespace posedb::storage
