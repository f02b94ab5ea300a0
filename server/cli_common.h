#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"
#include "core/status.h"
#include "geometry/mesh.h"
#include "geometry/mesh_io.h"
#include "geometry/part_analysis.h"

// What every posedb subcommand shares: option parsing and one-line errors.
namespace posedb::server {

inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// Prints "posedb: error: <message>" on stderr; returns kExitUsage.
int UsageError(std::string_view message);
// Prints "posedb: <status message>" (one line) on stderr; returns kExitFailure.
int Failure(const core::Status& status);

struct OptionSpec {
  std::string name;  // without the leading dashes
  bool takes_value = true;
  std::string help;
};

// Parses "--name value", "--name=value" and "--flag"; everything else is positional.
class ParsedArgs {
 public:
  // kInvalidArgument (reason "usage") for an unknown option or a missing value.
  static core::Result<ParsedArgs> Parse(const std::vector<std::string>& args,
                                        const std::vector<OptionSpec>& specs);

  const std::vector<std::string>& positional() const { return positional_; }
  bool Has(std::string_view name) const;
  std::optional<std::string> Get(std::string_view name) const;

  // Typed values; kInvalidArgument naming the option when the text is not a number.
  core::Result<double> GetDouble(std::string_view name, double fallback) const;
  core::Result<int> GetInt(std::string_view name, int fallback) const;

 private:
  std::vector<std::string> positional_;
  std::map<std::string, std::string, std::less<>> values_;
};

// The database a command works on: --db, else the environment's POSEDB_DATABASE, else
// ./posedb.sqlite. A SQLite file's path or a PostgreSQL URL (postgresql://user@host/db);
// storage::OpenStore opens either.
std::string DatabaseFrom(const ParsedArgs& args);
// The --db option's help line, alike for every command.
inline constexpr const char* kDatabaseHelp =
    "SQLite file or postgresql://user@host/db URL (default $POSEDB_DATABASE, else "
    "./posedb.sqlite)";

// "  --name VALUE  help" lines for a command's --help.
std::string OptionsHelp(const std::vector<OptionSpec>& specs);

// A command's arguments; or, when `args` is empty, the exit code of a command that is done
// already: 0 after printing `help` and the options for --help, kExitUsage after the usage
// error line.
struct CommandArgs {
  std::optional<ParsedArgs> args;
  int exit_code = 0;
};
CommandArgs ParseCommandArgs(const std::vector<std::string>& raw_args,
                             const std::vector<OptionSpec>& specs, const char* help);

// The options every command that analyses a mesh takes: --unit, --format and pose options.
std::vector<OptionSpec> PartOptionSpecs();
core::Result<geometry::PartOptions> PartOptionsFrom(const ParsedArgs& args);

// --unit and --format; kInvalidArgument naming the option.
core::Result<geometry::LoadOptions> LoadOptionsFrom(const ParsedArgs& args);

// Reads and parses a mesh file in a child process (a parser crash becomes an error line, not a
// crash of posedb). The format defaults to the extension; files beside the mesh (a glTF's
// .bin) may be read.
core::Result<geometry::LoadedMesh> LoadMeshFile(const std::string& path,
                                                geometry::LoadOptions options);

// LoadMeshFile, then AnalyzePart, with the convex hull started as soon as the parser child
// has sent the final vertices, while it still analyses the topology (the two overlap on two
// cores). `load_ms`, when given, gets the time until the mesh was loaded.
core::Result<geometry::PartAnalysis> AnalyzeMeshFile(const std::string& path,
                                                     geometry::LoadOptions load_options,
                                                     const geometry::PartOptions& part_options,
                                                     double* load_ms = nullptr);

}  // namespace posedb::server
