# The matching layer without HTTP: the match service's slots and queue, and camera calibrations
# as JSON.
posedb_test(NAME matching_tests
  SRCS match_service_test.cc calibration_json_test.cc
  DEPS posedb::matching posedb::storage posedb::test_support)

# The index the poses job stores, from jobs of the real server, against the one the stored
# renders give.
posedb_test(NAME matching_server_tests
  SRCS job_index_test.cc
  DEPS posedb::matching posedb::storage posedb::test_support nlohmann_json::nlohmann_json
       PkgConfig::HTTPLIB
  LABELS integration)
