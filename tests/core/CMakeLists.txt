posedb_test(NAME core_tests
  SRCS status_test.cc
  DEPS posedb::core)
