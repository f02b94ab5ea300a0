# The API layer's own machinery, without HTTP: the match service's slots and queue, and the
# one table from status codes to HTTP statuses (with the job queue's retry policy beside it).
posedb_test(NAME api_tests
  SRCS match_service_test.cc problem_test.cc
  DEPS posedb::api posedb::storage posedb::test_support)
