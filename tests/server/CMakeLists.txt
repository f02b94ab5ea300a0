posedb_test(NAME cli_tests
  SRCS cli_poses_test.cc
  DEPS posedb::test_support nlohmann_json::nlohmann_json
  LABELS integration)
