# The core layer alone; png_test.cc also decodes with OpenCV's imgcodecs as an independent check,
# png_plain_test.cc writes its PNGs with libpng and zlib.
posedb_test(NAME core_tests
  SRCS status_test.cc sha256_test.cc image_test.cc png_test.cc png_plain_test.cc bytes_test.cc
       random_test.cc mutex_test.cc utf8_test.cc
  DEPS posedb::core ${OpenCV_LIBS} PNG::PNG)
target_include_directories(core_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
