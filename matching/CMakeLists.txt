# Matching between vision/ and api/ (docs/DESIGN.md section 4): the match service (pose indexes
# and cameras in memory, the match slots) and the calibration JSON that stored cameras hold. It
# knows no HTTP and no job; nlohmann-json is the vocabulary of the stored calibrations.
posedb_library(NAME matching
  SRCS calibration_json.cc index_from_renders.cc match_service.cc
  DEPS posedb::vision posedb::storage posedb::core nlohmann_json::nlohmann_json)
