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

# HTTPS (issue 19): curl, cpp-httplib's client and a raw OpenSSL client against the real
# server, with certificates made by the openssl tool at test time (tests/support/test_pki.h).
posedb_test(NAME tls_tests
  SRCS tls_test.cc
  DEPS posedb::test_support nlohmann_json::nlohmann_json PkgConfig::HTTPLIB OpenSSL::SSL
       OpenSSL::Crypto
  LABELS integration)

# Slowloris and trickled bodies against the real server (issue 19, docs/RELIABILITY.md).
posedb_test(NAME slow_client_tests
  SRCS slow_clients_test.cc
  DEPS posedb_vision_synthetic posedb::test_support nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
       OpenSSL::SSL OpenSSL::Crypto
  LABELS integration slow)

# Two API nodes and a `posedb worker` process on one PostgreSQL database (issue 17), on the
# cluster scripts/test starts.
posedb_test(NAME scale_out_tests
  SRCS scale_out_test.cc
  DEPS posedb::test_support posedb::storage posedb_vision_synthetic nlohmann_json::nlohmann_json
       PkgConfig::HTTPLIB posedb::test_pg
  LABELS integration)
