posedb_test(NAME jobs_tests
  SRCS mesh_parse_sandbox_test.cc worker_pool_test.cc
  DEPS posedb::jobs posedb::geometry posedb::storage posedb::test_support
    nlohmann_json::nlohmann_json)
