# The renderer, measured on real OSMesa pictures.
posedb_test(NAME render_tests
  SRCS
    picture_checks.cc
    renderer_test.cc
    top_view_test.cc
    pictures_test.cc
    threads_test.cc
  DEPS posedb::render posedb::geometry posedb::test_support ${OpenCV_LIBS})
target_include_directories(render_tests PRIVATE ${OpenCV_INCLUDE_DIRS})

# `posedb render` run as a user runs it.
posedb_test(NAME render_cli_tests
  SRCS cli_render_test.cc
  DEPS posedb::test_support nlohmann_json::nlohmann_json ${OpenCV_LIBS}
  LABELS integration)
target_include_directories(render_cli_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
