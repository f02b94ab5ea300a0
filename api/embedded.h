#pragma once

#include <string_view>

// Static files compiled into the binary (cmake/embed_file.cmake).
namespace posedb::embedded {

std::string_view OpenApiYaml();
std::string_view DashboardHtml();

}  // namespace posedb::embedded
