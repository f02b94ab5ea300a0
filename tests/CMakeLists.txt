include(GoogleTest)
find_package(GTest REQUIRED)

add_subdirectory(core)
add_subdirectory(geometry)
foreach(layer render physics vision storage)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
add_subdirectory(jobs)
add_subdirectory(server)

# The layer graph of DESIGN.md section 4, checked on every test run.
add_test(NAME LayerIncludes COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers)
set_tests_properties(LayerIncludes PROPERTIES LABELS unit)
