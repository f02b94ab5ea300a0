# posedb_library(NAME name SRCS ... [DEPS ...] [PRIVATE_DEPS ...])
#
# One library per layer folder, all built alike: target posedb_<name>, alias posedb::<name>,
# include root at the repository top so that includes read "geometry/mesh.h".
function(posedb_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target posedb_${ARG_NAME})
  add_library(${target} STATIC ${ARG_SRCS})
  add_library(posedb::${ARG_NAME} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_features(${target} PUBLIC cxx_std_20)
endfunction()

# posedb_test(NAME name SRCS ... DEPS ... [LABELS ...])
#
# One GoogleTest executable per layer; every TEST becomes its own ctest entry.
function(posedb_test)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;DEPS;LABELS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${ARG_NAME} PRIVATE
    POSEDB_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    POSEDB_BINARY="$<TARGET_FILE:posedb>")
  add_dependencies(${ARG_NAME} posedb)
  set(labels ${ARG_LABELS})
  if(NOT labels)
    set(labels unit)
  endif()
  gtest_discover_tests(${ARG_NAME}
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${labels}" TIMEOUT 600)
endfunction()

# posedb_embed(OUT_VAR SYMBOL file ...): generates one .cc per file defining
# `std::string_view posedb::embedded::<SYMBOL>()`, rebuilt when the file changes; appends the
# generated sources to OUT_VAR. SYMBOL is followed by an index for each further file.
function(posedb_embed out_var symbol input)
  get_filename_component(input_abs "${input}" ABSOLUTE)
  set(output "${CMAKE_CURRENT_BINARY_DIR}/embedded_${symbol}.cc")
  add_custom_command(
    OUTPUT "${output}"
    COMMAND ${CMAKE_COMMAND} -DINPUT=${input_abs} -DOUTPUT=${output} -DSYMBOL=${symbol}
            -P ${PROJECT_SOURCE_DIR}/cmake/embed_file.cmake
    DEPENDS "${input_abs}" ${PROJECT_SOURCE_DIR}/cmake/embed_file.cmake
    COMMENT "Embedding ${input}"
    VERBATIM)
  set(${out_var} ${${out_var}} "${output}" PARENT_SCOPE)
endfunction()
