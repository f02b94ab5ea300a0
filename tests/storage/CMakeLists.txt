posedb_test(NAME storage_tests
  SRCS sqlite_store_test.cc
  DEPS posedb::storage posedb::test_support SQLite::SQLite3)
