# The API layer's own machinery, without HTTP: the views of stored records, and the one table
# from status codes to HTTP statuses (with the job queue's retry policy).
posedb_test(NAME api_tests
  SRCS problem_test.cc resource_json_test.cc
  DEPS posedb::api posedb::storage posedb::test_support)
