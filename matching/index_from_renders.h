#pragma once

#include <string>

#include "core/result.h"
#include "storage/store.h"
#include "vision/pose_index.h"

// A model's match index built from its stored renders (docs/DESIGN.md section 2 step 12). The
// poses job builds and stores the index itself (jobs/poses_job.cc) from the same pixels; this is
// the build for databases written before it did, and the reference its test compares with.
namespace posedb::matching {

// Decodes every pose's mask render (and its shaded render and height map where stored) and
// builds the index with source_sha256 = storage::MatchIndexSourceSha256 of the renders.
// kFailedPrecondition "no_renders" for a pose without a mask; errors of the store, of decoding
// (kInvalidContent) and of vision::BuildModelIndex. Thread-safe (the store's).
core::Result<vision::ModelIndex> ModelIndexFromStoredRenders(storage::Store& store,
                                                             const std::string& model_id);

}  // namespace posedb::matching
