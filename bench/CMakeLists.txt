find_package(benchmark REQUIRED)

# Writes the benchmark meshes (binary STL) into a folder: real parts from ../shared/testdata and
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
