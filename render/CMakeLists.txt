# Render depends on geometry and core. OSMesa lives only in osmesa_renderer.cc, OpenGL only in
# the .cc files of this folder, OpenCV (text, drawing) only here and in vision/ (docs/STYLE.md
# rule 3). PNG encoding is core/png.h.
posedb_library(NAME render
  SRCS
    gl_renderer.cc
    osmesa_renderer.cc
    top_view.cc
    overview.cc
    landing_map.cc
    contact_sheet.cc
    part_renders.cc
  DEPS posedb::geometry posedb::core Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc ${CMAKE_DL_LIBS})
# OSMesa's headers only: the library is opened at run time (osmesa_renderer.cc).
target_include_directories(posedb_render PRIVATE ${OSMESA_INCLUDE_DIRS})
target_include_directories(posedb_render PRIVATE ${OpenCV_INCLUDE_DIRS})
