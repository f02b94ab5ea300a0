posedb_library(NAME core
  SRCS status.cc logging.cc
  DEPS Threads::Threads)
