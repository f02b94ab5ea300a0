# The API layer's own machinery, without HTTP: the match service's slots and queue, camera JSON,
# the views of stored records, and the one table from status codes to HTTP statuses (with the
# job queue's retry policy).
posedb_test(NAME api_tests
  SRCS match_service_test.cc problem_test.cc camera_json_test.cc resource_json_test.cc
  DEPS posedb::api posedb::storage posedb::test_support)
