find_package(benchmark REQUIRED)

# Writes the benchmark meshes (binary STL) into a folder: real parts from tests/data/meshes and
# generated ones of known size.
add_executable(make_bench_meshes make_bench_meshes.cc)
target_link_libraries(make_bench_meshes PRIVATE posedb::test_support posedb::geometry)

# In-process timing of the geometry pipeline, stage by stage.
add_executable(poses_benchmark poses_benchmark.cc)
target_link_libraries(poses_benchmark PRIVATE posedb::geometry posedb::test_support
                      benchmark::benchmark)

# Top views, overview and contact sheet on OSMesa, one core: ms per pose image and per part.
if(TARGET posedb_render)
  add_executable(render_benchmark render_benchmark.cc)
  target_link_libraries(render_benchmark PRIVATE posedb::render posedb::geometry
                        posedb::test_support benchmark::benchmark)
endif()

# Drop-test throughput (physics/, Bullet): drops per second for 100- and 500-vertex hulls.
if(TARGET posedb_physics)
  add_executable(drop_benchmark drop_benchmark.cc)
  target_link_libraries(drop_benchmark PRIVATE posedb::physics posedb::geometry
                        posedb::test_support benchmark::benchmark)
endif()

# Matching (vision/): pose accuracy, sub-pixel position and angle, latency at 640x480 and
# 1920x1080, on synthetic frames made from OSMesa renders of real parts.
if(TARGET posedb_vision AND TARGET posedb_vision_synthetic)
  add_executable(match_benchmark match_benchmark.cc)
  target_link_libraries(match_benchmark PRIVATE posedb_vision_synthetic posedb::vision
                        posedb::render posedb::geometry posedb::test_support)
endif()

# Segmentation (vision::Segment) of a synthetic 1280 x 960 cell frame, with and without the
# registered empty table: ms per frame, one thread.
if(TARGET posedb_vision AND TARGET posedb_vision_synthetic)
  add_executable(segment_benchmark segment_benchmark.cc)
  target_link_libraries(segment_benchmark PRIVATE posedb_vision_synthetic posedb::vision
                        benchmark::benchmark)
endif()

# Frame decoding (vision::DecodeFrame, RawFrame) of a synthetic 1280 x 960 and 640 x 480 cell
# frame as OpenCV writes PNG (defaults, level 6, level 1) and JPEG q90, gray and colour: ms per
# frame, one thread. Also writes the frames for bench/match_frames.sh.
if(TARGET posedb_vision AND TARGET posedb_vision_synthetic)
  add_executable(frame_decode_benchmark frame_decode_benchmark.cc)
  target_link_libraries(frame_decode_benchmark PRIVATE posedb_vision_synthetic posedb::vision
                        benchmark::benchmark opencv_imgcodecs opencv_imgproc opencv_core)
  target_include_directories(frame_decode_benchmark PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()

# Matching on perspective cell frames (issue 15): 1280 x 960, 500 mm up, tilted 2.5 and 10
# degrees, barrel distortion; found, pose, ADD-S, COM and angle errors, touching pairs, latency.
if(TARGET posedb_vision_cell_scenes)
  add_executable(match_scene_benchmark match_scene_benchmark.cc)
  target_link_libraries(match_scene_benchmark PRIVATE posedb_vision_cell_scenes posedb::vision
                        posedb::test_support opencv_imgcodecs opencv_core)
  target_include_directories(match_scene_benchmark PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()

# The measured cuboid series against the quasi-static probabilities and the landing estimate
# under a drop protocol (bench/RESULTS.md, "Landing frequencies").
if(TARGET posedb_physics)
  add_executable(landing_cuboids landing_cuboids.cc)
  target_link_libraries(landing_cuboids PRIVATE posedb::physics posedb::geometry
                        posedb::test_support)
endif()

# The job queue's capacity on SQLite or PostgreSQL (issue 17): claims per second and claim
# latency with 1, 2 and 4 claimers, each claim completed (bench/RESULTS.md).
add_executable(queue_benchmark queue_benchmark.cc)
target_link_libraries(queue_benchmark PRIVATE posedb::storage posedb::core)

# Worker pick-up latency on PostgreSQL with and without LISTEN/NOTIFY (issue 17): from a job's
# enqueue through one store to its start on an idle worker pool on another (bench/RESULTS.md).
add_executable(pickup_benchmark pickup_benchmark.cc)
target_link_libraries(pickup_benchmark PRIVATE posedb::jobs posedb::storage posedb::core)
