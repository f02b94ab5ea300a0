# Quick unit tests of the physics layer (and of api/drop_json.h, which encodes its results).
posedb_test(NAME physics_tests
  SRCS
    rigid_body_test.cc
    drop_simulation_test.cc
    drop_statistics_test.cc
    drop_json_test.cc
    landing_estimate_test.cc
  DEPS posedb::physics posedb::api posedb::test_support)

# Drop tests of real size (thousands of drops per part) and the CLI: seconds, not minutes.
posedb_test(NAME physics_slow_tests
  SRCS
    drop_validation_test.cc
    drop_cli_test.cc
  DEPS posedb::physics posedb::test_support nlohmann_json::nlohmann_json
  LABELS slow)
