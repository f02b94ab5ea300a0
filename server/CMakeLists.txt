add_executable(posedb main.cc cli_poses.cc cli_common.cc)
target_link_libraries(posedb PRIVATE posedb::api posedb::jobs posedb::geometry posedb::core)
target_compile_definitions(posedb PRIVATE POSEDB_VERSION="${PROJECT_VERSION}")
