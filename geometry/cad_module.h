#pragma once

#include <optional>
#include <string_view>

#include "core/result.h"
#include "geometry/step_io.h"

// The CAD reader behind geometry/step_io.h, loaded on first use, and CAD formats by content.
namespace posedb::geometry {

// The reason of ReadCadFile's error when the module cannot be loaded.
inline constexpr char kReasonCadModule[] = "cad_module";

// The CAD format of `bytes` by their content: STEP by its `ISO-10303-21;` header, IGES by its
// fixed 80-column records with the section letter S or G in column 73, OCCT's BREP text by its
// `DBRep_DrawableShape` or `CASCADE Topology` header. nullopt for anything else (IFC STEP
// among it, see IsIfcStep). Thread-safe.
std::optional<CadFormat> CadFormatOf(std::string_view bytes);

// Whether `bytes` are STEP of the IFC schemas (buildings, not parts): left to assimp's IFC
// reader, which reads them, and never taken by CadFormatOf.
bool IsIfcStep(std::string_view bytes);

// "step", "iges", "brep".
std::string_view CadFormatName(CadFormat format);

// The CAD format a file name's extension (lower case, no dot) names: step, stp, p21; iges,
// igs; brep, brp. nullopt for any other.
std::optional<CadFormat> CadFormatOfExtension(std::string_view extension);

// Reads `bytes` with the module libposedb_step.so, found through $POSEDB_STEP_MODULE, beside
// the running executable (or in ../lib/posedb from it), or in the build tree it was built in.
// The result's own code, reason and message say how the read went; kUnavailable
// kReasonCadModule when the module cannot be loaded. Runs OCCT in this process: callers that
// must survive it use jobs/mesh_parse_sandbox.h. Thread-safe (reads are serialised).
core::Result<CadReadResult> ReadCadWithModule(std::string_view bytes,
                                              const CadReadRequest& request);

}  // namespace posedb::geometry
