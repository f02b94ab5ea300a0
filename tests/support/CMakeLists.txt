add_library(posedb_test_support STATIC test_paths.cc shapes.cc stl_writer.cc subprocess.cc
            server_process.cc job_wait.cc test_pki.cc)
add_library(posedb::test_support ALIAS posedb_test_support)
target_include_directories(posedb_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posedb_test_support PUBLIC posedb::geometry posedb::core
                      nlohmann_json::nlohmann_json PRIVATE PkgConfig::HTTPLIB)
target_compile_definitions(posedb_test_support PRIVATE
  POSEDB_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
  POSEDB_BINARY="$<TARGET_FILE:posedb>")

# Realistic cell-camera frames (cell_frames.h) for the vision tests and benchmarks; OpenCV only
# for the lens (cv::undistortPoints, cv::remap), privately.
add_library(posedb_cell_frames STATIC cell_frames.cc)
add_library(posedb::cell_frames ALIAS posedb_cell_frames)
target_include_directories(posedb_cell_frames PUBLIC ${PROJECT_SOURCE_DIR}
                           PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(posedb_cell_frames PUBLIC posedb::vision posedb::geometry Eigen3::Eigen
                      PRIVATE opencv_core opencv_imgproc opencv_calib3d)
