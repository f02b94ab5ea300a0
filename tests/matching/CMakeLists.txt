# The matching layer without HTTP: the match service's slots and queue, and camera calibrations
# as JSON.
posedb_test(NAME matching_tests
  SRCS match_service_test.cc calibration_json_test.cc
  DEPS posedb::matching posedb::storage posedb::test_support)
