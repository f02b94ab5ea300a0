posedb_test(NAME core_tests
  SRCS status_test.cc sha256_test.cc mutex_test.cc utf8_test.cc
  DEPS posedb::core)
