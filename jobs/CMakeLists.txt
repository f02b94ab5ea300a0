posedb_library(NAME jobs
  SRCS mesh_parse_sandbox.cc job_context.cc worker_pool.cc job_renders.cc part_steps.cc poses_job.cc drops_job.cc
  DEPS posedb::render posedb::physics posedb::vision posedb::geometry posedb::storage posedb::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
