# Synthetic camera frames from real renders and synthetic cell frames for segmentation, shared
# with bench/match_benchmark.cc and bench/segment_benchmark.cc.
add_library(posedb_vision_synthetic STATIC synthetic.cc segment_scene.cc)
target_link_libraries(posedb_vision_synthetic PUBLIC posedb::vision posedb::render posedb::geometry
                      posedb::test_support GTest::gtest PRIVATE ${OpenCV_LIBS})
target_include_directories(posedb_vision_synthetic PRIVATE ${OpenCV_INCLUDE_DIRS})

# Perspective cell scenes with ground truth for the matcher (cell_scenes.h): posedb's models,
# frames from the independent cell-frame renderer; shared with bench/match_scene_benchmark.cc.
add_library(posedb_vision_cell_scenes STATIC cell_scenes.cc)
target_link_libraries(posedb_vision_cell_scenes PUBLIC posedb_vision_synthetic posedb::cell_frames
                      posedb::vision GTest::gtest)

# Matching on real OSMesa renders: calibration, segmentation, index, poses and positions; frame
# decoding (its test encodes PNG and JPEG with libpng and libjpeg, and compares with imgcodecs).
posedb_test(NAME vision_tests
  SRCS
    camera_test.cc
    moments_test.cc
    pose_index_test.cc
    matcher_test.cc
    matcher_touching_test.cc
    segment_test.cc
    frame_io_test.cc
    outline_test.cc
  DEPS posedb_vision_synthetic posedb::vision posedb::test_support ${OpenCV_LIBS} PNG::PNG
       JPEG::JPEG)
target_include_directories(vision_tests PRIVATE ${OpenCV_INCLUDE_DIRS})

# Calibrations from realistic synthesised cell frames (tests/support/cell_frames.h): the
# synthesiser against the closed-form camera, the camera's pose over a chessboard, the lens from
# several views. Each frame is a 1280 x 960 render: slow.
posedb_test(NAME vision_calibration_tests
  SRCS cell_frames_test.cc camera_calibration_test.cc
  DEPS posedb::cell_frames posedb::vision posedb::test_support ${OpenCV_LIBS}
  LABELS slow)
target_include_directories(vision_calibration_tests PRIVATE ${OpenCV_INCLUDE_DIRS})

# Matching through a perspective cell camera (frames from tests/support/cell_frames.h) and the
# projection it verifies with, against a box's closed-form silhouette.
posedb_test(NAME vision_perspective_tests
  SRCS matcher_perspective_test.cc
  DEPS posedb_vision_synthetic posedb::cell_frames posedb::vision posedb::test_support
       ${OpenCV_LIBS}
  LABELS slow)
target_include_directories(vision_perspective_tests PRIVATE ${OpenCV_INCLUDE_DIRS})

# Cameras and POST /v1/match through the real server and `posedb match`; camera calibrations
# from synthesised chessboard frames.
posedb_test(NAME vision_server_tests
  SRCS match_server_test.cc camera_server_test.cc
  DEPS posedb_vision_synthetic posedb::cell_frames posedb::test_support
       nlohmann_json::nlohmann_json PkgConfig::HTTPLIB ${OpenCV_LIBS}
  LABELS integration)
target_include_directories(vision_server_tests PRIVATE ${OpenCV_INCLUDE_DIRS})

# Frame sources (folders, video files, missing and unreadable sources) and frame encoding:
# posedb::vision_capture, with OpenCV's videoio, in a binary of its own.
posedb_test(NAME vision_capture_tests
  SRCS frame_source_test.cc
  DEPS posedb::vision_capture posedb::vision posedb::test_support opencv_videoio opencv_imgcodecs
       opencv_imgproc opencv_core)
target_include_directories(vision_capture_tests PRIVATE ${OpenCV_INCLUDE_DIRS})

# Matching on perspective cell frames (1280 x 960, tilted, barrel distortion, shading and noise):
# every isolated part found, the COM within the floor that holds today. Slow: each frame is a
# supersampled render.
posedb_test(NAME vision_scene_tests
  SRCS match_scene_test.cc
  DEPS posedb_vision_cell_scenes posedb::vision posedb::test_support
  LABELS slow)
