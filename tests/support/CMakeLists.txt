add_library(posedb_test_support STATIC test_paths.cc shapes.cc stl_writer.cc subprocess.cc
            server_process.cc job_wait.cc)
add_library(posedb::test_support ALIAS posedb_test_support)
target_include_directories(posedb_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posedb_test_support PUBLIC posedb::geometry posedb::core
                      nlohmann_json::nlohmann_json PRIVATE PkgConfig::HTTPLIB)
target_compile_definitions(posedb_test_support PRIVATE
  POSEDB_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
  POSEDB_BINARY="$<TARGET_FILE:posedb>")
