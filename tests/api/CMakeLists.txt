# The API layer's own machinery, without HTTP: the match service's slots and queue, the views
# of stored records.
posedb_test(NAME api_tests
  SRCS match_service_test.cc resource_json_test.cc
  DEPS posedb::api posedb::storage posedb::test_support)
