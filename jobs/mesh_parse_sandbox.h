#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>

#include "core/result.h"
#include "geometry/mesh.h"
#include "geometry/mesh_io.h"

// Parsing untrusted mesh files in a child process (docs/DESIGN.md section 7), so that a parser that
// crashes, loops or eats memory fails one load, never the caller.
namespace posedb::jobs {

struct SandboxLimits {
  std::size_t address_space_bytes = std::size_t{4} << 30;  // RLIMIT_AS of the child
  int cpu_seconds = 60;                                    // RLIMIT_CPU of the child
  int wall_ms = 120'000;                                   // killed after this long
};

enum class SandboxLaunch {
  // fork() only: cheap, but only safe from a process that has one thread (the CLI).
  kFork,
  // fork() and exec `helper_binary kParseMeshSubcommand`: safe from a multi-threaded server.
  kForkExec,
};

struct SandboxOptions {
  SandboxLaunch launch = SandboxLaunch::kForkExec;
  std::string helper_binary = "/proc/self/exe";
  SandboxLimits limits;
  // Polled about every kCancelPollMs while the child works; returning true kills the child
  // and fails the load with kCancelled "cancelled".
  std::function<bool()> cancelled;
};

inline constexpr int kCancelPollMs = 20;

// The reason of LoadMeshIsolated's kInternal error for a reply that is truncated or garbled.
inline constexpr char kReasonSandboxBadReply[] = "sandbox_bad_reply";

// The hidden subcommand that runs the child side: `posedb __parse-mesh`.
inline constexpr std::string_view kParseMeshSubcommand = "__parse-mesh";

// Parses `bytes` with geometry::ReadMeshFromMemory in a child process with the limits of
// `sandbox`: no file descriptors but its socket, an empty working directory, no core files,
// no file writes, and no filesystem access from the parser unless `options.external_files`
// allows files beside the mesh. RLIMIT_CPU is set between fork and exec; RLIMIT_AS is set by
// the child itself before it reads the mesh, so that a limit sized for parsing does not stop
// the helper binary from being mapped (the limit counts the helper's own mappings too). A
// kFork child starts as a copy of the caller, so it may also reuse memory the caller has
// mapped but freed; the limit bounds what it maps beyond that.
// The request (kForkExec only: a kFork child finds the bytes and options in its copy of the
// caller's memory) and the reply travel over one AF_UNIX socket pair, written and read by one
// poll loop with MSG_NOSIGNAL: a child that dies never raises SIGPIPE in the caller, and no
// process signal disposition is changed (the calling thread's mask is blocked across fork
// only).
// Errors: those of ReadMeshFromMemory, unchanged, except that running out of memory is
// "parser_memory_limit" here; kParserFailed "parser_crashed" when the parser died of a signal,
// "parser_memory_limit" when it ran out of memory (a failed allocation, or killed by SIGKILL
// before its CPU limit), "parser_timeout" past the CPU or wall-clock limit; kInternal
// "sandbox_failed" when the child could not be started, kReasonSandboxBadReply when its reply
// is truncated or garbled; kCancelled "cancelled" when sandbox.cancelled said so.
// With `options.on_vertices` set, the child sends the final vertices ahead of the rest and
// the callback runs here, in the caller's thread, as soon as they have arrived, while the
// child still analyses the topology.
// The child is always reaped. Thread-safe with kForkExec; kFork only from a process with one
// thread.
core::Result<geometry::LoadedMesh> LoadMeshIsolated(std::string_view bytes,
                                                    const geometry::LoadOptions& options,
                                                    const SandboxOptions& sandbox);

// The child side of kForkExec: reads one request from stdin, writes the reply to stdout.
// Returns the process exit code.
int RunMeshParseChild();

}  // namespace posedb::jobs
