posedb_library(NAME jobs
  SRCS mesh_parse_sandbox.cc job_context.cc worker_pool.cc poses_job.cc
  DEPS posedb::render posedb::geometry posedb::storage posedb::core)
