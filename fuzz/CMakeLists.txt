# libFuzzer targets (clang only): configure a separate build with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DPOSEDB_FUZZ=ON \
#       -DPOSEDB_BUILD_TESTS=OFF -DPOSEDB_BUILD_BENCH=OFF
# POSEDB_FUZZ instruments every posedb library for coverage (-fsanitize=fuzzer-no-link), so
# the fuzzers are guided by the server's own code. fuzz/run.sh builds and runs them.
add_executable(fuzz_mesh_parse fuzz_mesh_parse.cc)
target_link_libraries(fuzz_mesh_parse PRIVATE posedb::geometry)
target_compile_options(fuzz_mesh_parse PRIVATE -fsanitize=fuzzer,address)
target_link_options(fuzz_mesh_parse PRIVATE -fsanitize=fuzzer,address)
# The CAD reader is a module that geometry opens on the first STEP, IGES or BREP input.
add_dependencies(fuzz_mesh_parse posedb_step)

add_executable(fuzz_http_request fuzz_http_request.cc)
target_link_libraries(fuzz_http_request PRIVATE posedb::api posedb::storage)
target_compile_options(fuzz_http_request PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_http_request PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_frame_decode fuzz_frame_decode.cc)
target_link_libraries(fuzz_frame_decode PRIVATE posedb::vision)
target_compile_options(fuzz_frame_decode PRIVATE -fsanitize=fuzzer,address)
target_link_options(fuzz_frame_decode PRIVATE -fsanitize=fuzzer,address)
