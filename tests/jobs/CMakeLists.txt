posedb_test(NAME jobs_tests
  SRCS mesh_parse_sandbox_test.cc
  DEPS posedb::jobs posedb::geometry posedb::test_support)
