posedb_test(NAME cli_tests
  SRCS cli_poses_test.cc launcher_test.cc
  DEPS posedb::test_support nlohmann_json::nlohmann_json
  LABELS integration)

posedb_test(NAME server_tests
  SRCS server_test.cc auth_test.cc drops_test.cc
  DEPS posedb::test_support nlohmann_json::nlohmann_json PkgConfig::HTTPLIB ${OpenCV_LIBS}
  LABELS integration)

# `posedb watch` (posedb-watch) against the real server; the test writes its video files with
# OpenCV's videoio.
posedb_test(NAME watch_tests
  SRCS watch_test.cc
  DEPS posedb_vision_synthetic posedb::test_support nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
       ${OpenCV_LIBS} opencv_videoio
  LABELS integration)
target_include_directories(watch_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
