posedb_library(NAME jobs
  SRCS mesh_parse_sandbox.cc
  DEPS posedb::geometry posedb::core)
