posedb_test(NAME cli_tests
  SRCS cli_poses_test.cc launcher_test.cc
  DEPS posedb::test_support nlohmann_json::nlohmann_json
  LABELS integration)

posedb_test(NAME server_tests
  SRCS server_test.cc auth_test.cc drops_test.cc
  DEPS posedb::test_support nlohmann_json::nlohmann_json PkgConfig::HTTPLIB ${OpenCV_LIBS}
  LABELS integration)
