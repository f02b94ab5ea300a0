#include "geometry/cad_module.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

namespace posedb::geometry {
namespace {

bool StartsWith(std::string_view text, std::string_view prefix) {
  return text.substr(0, prefix.size()) == prefix;
}

// The first records of an IGES file: 80 columns (72 of data, the section letter, a sequence
// number), the first two in the Start or Global section. Lines end in LF, CR LF or CR alone.
bool LooksLikeIges(std::string_view bytes) {
  int records = 0;
  std::size_t line_start = 0;
  while (records < 2 && line_start < bytes.size()) {
    const std::size_t end = bytes.find_first_of("\r\n", line_start);
    const std::string_view line = bytes.substr(
        line_start, end == std::string_view::npos ? std::string_view::npos : end - line_start);
    if (line.size() != 80 || (line[72] != 'S' && line[72] != 'G')) return false;
    ++records;
    if (end == std::string_view::npos) break;
    line_start = end + 1;
    if (bytes[end] == '\r' && line_start < bytes.size() && bytes[line_start] == '\n') ++line_start;
  }
  return records > 0;
}

// The module's entry point, loaded once per process; null with `error` when it cannot be.
struct Module {
  CadReadFunction read = nullptr;
  std::string error;
};

std::vector<std::string> ModuleCandidates() {
  std::vector<std::string> paths;
  if (const char* path = std::getenv("POSEDB_STEP_MODULE"); path != nullptr && *path != '\0') {
    paths.emplace_back(path);
  }
  std::error_code error;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    paths.push_back((exe.parent_path() / kCadModuleFile).string());
    paths.push_back((exe.parent_path() / "../lib/posedb" / kCadModuleFile).string());
  }
#ifdef POSEDB_STEP_MODULE_DIR
  paths.push_back(std::string(POSEDB_STEP_MODULE_DIR) + "/" + kCadModuleFile);
#endif
  return paths;
}

const Module& LoadedModule() {
  static const Module module = [] {
    Module m;
    for (const std::string& path : ModuleCandidates()) {
      if (!std::filesystem::exists(path)) continue;
      void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (handle == nullptr) {
        const char* why = ::dlerror();
        m.error = path + ": " + (why != nullptr ? why : "dlopen failed");
        continue;
      }
      m.read = reinterpret_cast<CadReadFunction>(::dlsym(handle, kCadModuleEntry));
      if (m.read != nullptr) return m;
      m.error = path + " has no " + kCadModuleEntry;
    }
    if (m.error.empty()) m.error = std::string(kCadModuleFile) + " was not found";
    return m;
  }();
  return module;
}

// The text after leading whitespace and a UTF-8 byte-order mark.
std::string_view Trimmed(std::string_view bytes) {
  std::size_t start = 0;
  if (StartsWith(bytes, "\xEF\xBB\xBF")) start = 3;
  while (start < bytes.size() && start < 4096 &&
         (bytes[start] == ' ' || bytes[start] == '\t' || bytes[start] == '\r' ||
          bytes[start] == '\n')) {
    ++start;
  }
  return bytes.substr(start);
}

}  // namespace

bool IsIfcStep(std::string_view bytes) {
  const std::string_view text = Trimmed(bytes);
  if (!StartsWith(text, "ISO-10303-21;")) return false;
  const std::string_view header = text.substr(0, std::min<std::size_t>(text.size(), 1 << 16));
  const std::size_t schema = header.find("FILE_SCHEMA");
  if (schema == std::string_view::npos) return false;
  const std::size_t name = header.find_first_not_of(" \t\r\n(\'", schema + 11);
  return name != std::string_view::npos && header.substr(name, 3) == "IFC";
}

std::optional<CadFormat> CadFormatOf(std::string_view bytes) {
  const std::string_view text = Trimmed(bytes);
  if (StartsWith(text, "ISO-10303-21;")) {
    return IsIfcStep(bytes) ? std::nullopt : std::optional(CadFormat::kStep);
  }
  if (StartsWith(text, "DBRep_DrawableShape") || StartsWith(text, "CASCADE Topology")) {
    return CadFormat::kBrep;
  }
  if (LooksLikeIges(bytes)) return CadFormat::kIges;
  return std::nullopt;
}

std::string_view CadFormatName(CadFormat format) {
  switch (format) {
    case CadFormat::kStep:
      return "step";
    case CadFormat::kIges:
      return "iges";
    case CadFormat::kBrep:
      return "brep";
  }
  return "step";
}

std::optional<CadFormat> CadFormatOfExtension(std::string_view extension) {
  if (extension == "step" || extension == "stp" || extension == "p21") return CadFormat::kStep;
  if (extension == "iges" || extension == "igs") return CadFormat::kIges;
  if (extension == "brep" || extension == "brp") return CadFormat::kBrep;
  return std::nullopt;
}

core::Result<CadReadResult> ReadCadWithModule(std::string_view bytes,
                                              const CadReadRequest& request) {
  const Module& module = LoadedModule();
  if (module.read == nullptr) {
    return core::UnavailableError(kReasonCadModule,
                                  "the STEP/IGES reader is not available: " + module.error);
  }
  CadReadResult result;
  module.read(bytes, request, &result);
  return result;
}

}  // namespace posedb::geometry
