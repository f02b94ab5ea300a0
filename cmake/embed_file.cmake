# cmake -DINPUT=file -DOUTPUT=file.cc -DSYMBOL=name -P embed_file.cmake
#
# Writes a C++ source defining `std::string_view posedb::embedded::SYMBOL()` with the bytes of
# INPUT, so static assets (openapi.yaml, the dashboard) ship inside the one posedb binary.
file(READ "${INPUT}" hex HEX)
string(LENGTH "${hex}" hex_length)
math(EXPR size "${hex_length} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "'\\\\x\\1'," bytes "${hex}")
string(REGEX REPLACE "(('\\\\x[0-9a-f][0-9a-f]',){24})" "\\1\n" bytes "${bytes}")
file(WRITE "${OUTPUT}.tmp"
  "// Generated from ${INPUT} by cmake/embed_file.cmake. Do not edit.\n"
  "#include <cstddef>\n#include <string_view>\n\n"
  "namespace posedb::embedded {\nnamespace {\n"
  "const char kBytes[] = {\n${bytes}\n'\\0'};\n}  // namespace\n\n"
  "std::string_view ${SYMBOL}() { return std::string_view(kBytes, ${size}); }\n\n"
  "}  // namespace posedb::embedded\n")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
