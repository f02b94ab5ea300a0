posedb_library(NAME api
  SRCS pose_json.cc
  DEPS posedb::geometry posedb::jobs posedb::core nlohmann_json::nlohmann_json)
