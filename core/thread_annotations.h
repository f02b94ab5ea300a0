#pragma once

// Clang's thread-safety annotations (https://clang.llvm.org/docs/ThreadSafetyAnalysis.html),
// checked by the clang build's -Wthread-safety (CMakeLists.txt) and empty for other compilers.
// Use them with core::Mutex (core/mutex.h): a member `GUARDED_BY(mu_)` may be read or written
// only while `mu_` is held, a function `REQUIRES(mu_)` is called with it held, one
// `EXCLUDES(mu_)` without it. docs/STYLE.md rule 16.

#if defined(__clang__)
#define POSEDB_THREAD_ANNOTATION(x) __attribute__((x))
#else
#define POSEDB_THREAD_ANNOTATION(x)
#endif

// A class whose objects are capabilities (a mutex).
#define CAPABILITY(x) POSEDB_THREAD_ANNOTATION(capability(x))
// An RAII class that acquires a capability in its constructor and releases it when destroyed.
#define SCOPED_CAPABILITY POSEDB_THREAD_ANNOTATION(scoped_lockable)

// Data members: read or written only while the capability is held; the pointee of a pointer
// member likewise.
#define GUARDED_BY(x) POSEDB_THREAD_ANNOTATION(guarded_by(x))
#define PT_GUARDED_BY(x) POSEDB_THREAD_ANNOTATION(pt_guarded_by(x))

// Lock ordering between capabilities.
#define ACQUIRED_BEFORE(...) POSEDB_THREAD_ANNOTATION(acquired_before(__VA_ARGS__))
#define ACQUIRED_AFTER(...) POSEDB_THREAD_ANNOTATION(acquired_after(__VA_ARGS__))

// Functions: called with the capabilities held (exclusively or shared), or without them.
#define REQUIRES(...) POSEDB_THREAD_ANNOTATION(requires_capability(__VA_ARGS__))
#define REQUIRES_SHARED(...) POSEDB_THREAD_ANNOTATION(requires_shared_capability(__VA_ARGS__))
#define EXCLUDES(...) POSEDB_THREAD_ANNOTATION(locks_excluded(__VA_ARGS__))

// Functions that acquire or release capabilities (no argument: `this`).
#define ACQUIRE(...) POSEDB_THREAD_ANNOTATION(acquire_capability(__VA_ARGS__))
#define ACQUIRE_SHARED(...) POSEDB_THREAD_ANNOTATION(acquire_shared_capability(__VA_ARGS__))
#define RELEASE(...) POSEDB_THREAD_ANNOTATION(release_capability(__VA_ARGS__))
#define RELEASE_SHARED(...) POSEDB_THREAD_ANNOTATION(release_shared_capability(__VA_ARGS__))
#define TRY_ACQUIRE(...) POSEDB_THREAD_ANNOTATION(try_acquire_capability(__VA_ARGS__))
#define TRY_ACQUIRE_SHARED(...) POSEDB_THREAD_ANNOTATION(try_acquire_shared_capability(__VA_ARGS__))

// A function that checks at run time that the capability is held, from where on the analysis
// assumes it.
#define ASSERT_CAPABILITY(x) POSEDB_THREAD_ANNOTATION(assert_capability(x))
// A function returning a reference to the capability.
#define RETURN_CAPABILITY(x) POSEDB_THREAD_ANNOTATION(lock_returned(x))

// Turns the analysis off for one function: only for what it cannot follow, with a comment why.
#define NO_THREAD_SAFETY_ANALYSIS POSEDB_THREAD_ANNOTATION(no_thread_safety_analysis)
