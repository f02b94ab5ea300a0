include(GoogleTest)
find_package(GTest REQUIRED)

add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(jobs)
add_subdirectory(server)
