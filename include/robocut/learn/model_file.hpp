// PPO model files: the actor, the critic, the observation normalisation, the training counters
// and (optionally) the optimiser state, so training resumes where it stopped.
//
// Layout (docs/learning.md):
//   robocut-ppo v2\n
//   checksum fnv1a64 <16 hex digits>\n       -- of everything after this line
//   <key> <value>\n ...                      -- text header: shapes, counters, provenance
//   data <bytes>\n
//   <bytes>: the actor's and the critic's parameters as little-endian IEEE-754 floats (the
//   learner's precision), the normalisation (mean, m2, count) as doubles, then, if stored, the
//   Adam moments (actor m, v; critic m, v) as floats
//
// v1 files (everything in doubles, written by the double-precision learner) are still read: the
// parameters and moments are rounded to float, a value beyond float's range is refused.
//
// Written to a temporary file, fsynced and renamed over the target (common::write_file_atomic).
// Same seed and same inputs give the same bytes (no time stamps, no host names). A file that is
// not a model, of another version, truncated, corrupt, or of a shape this configuration does not
// build is refused with a FormatError naming the file and the problem.
#pragma once

#include <string>

#include "robocut/learn/ppo.hpp"

namespace robocut::learn {

struct ModelInfo {
  std::string knife;       ///< "fruit" / "serrated" / "-"
  std::string trained_on;  ///< foods, comma-separated, or "-"
  std::int64_t slices = 0;
};

inline constexpr const char* kModelMagic = "robocut-ppo";
inline constexpr int kModelFileVersion = 2;
/// The oldest version this build still reads.
inline constexpr int kModelFileOldestVersion = 1;

/// The file's bytes.
std::string serialize_model(const Ppo& ppo, const ModelInfo& info, bool with_optimizer = true);
/// Replace `ppo`'s networks, normalisation, counters (and optimiser state if stored) with the
/// file's; `ppo` is untouched when it throws. `src` names the file in messages.
ModelInfo deserialize_model(const std::string& bytes, const std::string& src, Ppo& ppo);

void save_model(const std::string& path, const Ppo& ppo, const ModelInfo& info,
                bool with_optimizer = true);
ModelInfo load_model(const std::string& path, Ppo& ppo);
/// Load a model to go on learning from, the same way in robocutd and in lockstep: a file with
/// optimiser state resumes where it stopped (moments, step counts, learning-rate schedule); one
/// without (a shipped `--slim` model) starts its fine-tuning with a fresh optimiser and schedule,
/// as `robocut-learn train --init` and `robocut-eval` fine-tune.
ModelInfo load_model_to_train(const std::string& path, Ppo& ppo);

}  // namespace robocut::learn
