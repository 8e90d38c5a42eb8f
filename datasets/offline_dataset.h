// OfflineDataset: what a D4RL-layout HDF5 file holds, and reading/writing it.
//
// Keys and dtypes follow D4RL bit for bit (facts.md §2.1): observations, actions, rewards,
// terminals, timeouts, next_observations (optional), infos/qpos, infos/qvel, infos/goal and
// metadata/*. Reading accepts files as h5py wrote them for D4RL: bool enums (or integer/float
// flags), float32 or float64 arrays, (N, 1) rewards/terminals squeezed, and no timeouts key
// (then D4RL's every-1000-steps rule is applied, see SynthesizeTimeouts).
//
// afbench files also carry, as attributes, N and a content hash on the root group and a
// checksum on each array, so a loader can tell a complete file from a damaged one.
//
// Arrays are column-major with one column per transition: observations (obs_dim x N) is the
// same memory as D4RL's row-major (N, obs_dim).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <variant>
#include <vector>

namespace afb::data {

// A float array in metadata (policy weights), row-major as stored.
struct FloatArray {
  std::vector<int64_t> shape;
  std::vector<float> values;
  bool operator==(const FloatArray&) const = default;
};
// One metadata entry: string, integer, float or float array.
using MetaValue = std::variant<std::string, int64_t, double, FloatArray>;
// Metadata keyed by the path below "metadata/": "algorithm", "policy/fc0/weight", ...
using Metadata = std::map<std::string, MetaValue>;

// Provenance keys afbench records in metadata (every generated or imported dataset).
inline constexpr char kMetaVersion[] = "afbench/version";  // AFB_VERSION that wrote the file
inline constexpr char kMetaRecipe[] = "afbench/recipe";    // how the data was made
inline constexpr char kMetaSeed[] = "afbench/seed";        // the seed it was made with
inline constexpr char kMetaTask[] = "afbench/task";        // the task it was made for

// Root and per-array attributes afbench writes.
inline constexpr char kAttrNumTransitions[] = "afbench_num_transitions";
inline constexpr char kAttrContentHash[] = "afbench_content_hash";
inline constexpr char kAttrChecksum[] = "afbench_checksum";

struct OfflineDataset {
  int64_t size = 0;  // N transitions
  int obs_dim = 0;
  int act_dim = 0;

  // --- the D4RL core ---
  std::vector<float> observations;    // (obs_dim x N)
  std::vector<float> actions;         // (act_dim x N); empty if not read
  std::vector<float> rewards;         // (N)
  std::vector<uint8_t> terminals;     // (N) 1 = MDP termination
  std::vector<uint8_t> timeouts;      // (N) 1 = time-limit end (or maze2d goal reached)
  bool timeouts_synthesized = false;  // the file had none: D4RL's every-1000-steps rule

  // --- optional ---
  std::vector<float> next_observations;  // (obs_dim x N) or empty
  int nq = 0;
  int nv = 0;
  int goal_dim = 0;
  std::vector<float> qpos;   // (nq x N) infos/qpos, or empty
  std::vector<float> qvel;   // (nv x N) infos/qvel, or empty
  std::vector<float> goals;  // (goal_dim x N) infos/goal, or empty

  Metadata metadata;

  // Throws afb::Error if array sizes disagree with size and the dims.
  void CheckConsistent() const;
  const float* observation(int64_t i) const { return observations.data() + i * obs_dim; }
};

// What to read. Skipping what a caller does not need keeps big files fast to load.
struct ReadOptions {
  bool observations = true;
  bool actions = true;
  bool next_observations = true;
  bool infos = true;  // infos/qpos, infos/qvel, infos/goal
  bool metadata = true;
  int max_episode_steps = 1000;  // only for files without timeouts
  // The task's sizes, when the reader knows the task: a file whose columns differ is refused
  // from its header, before anything is read (0: not checked).
  int expect_obs_dim = 0;
  int expect_act_dim = 0;
};

// Reads a file; throws one afb::Error line "<path>: <first problem>" if anything is wrong
// (missing key, mismatched N, bad dtype, non-finite value, checksum mismatch, HDF5 error).
OfflineDataset ReadDataset(const std::string& path, const ReadOptions& options = {});

// Reads what it can and appends every problem found ("<path>: <problem>") to `problems`.
// Used by `afbench dataset validate`, which reports them all.
OfflineDataset ReadDatasetCollecting(const std::string& path, const ReadOptions& options,
                                     std::vector<std::string>* problems);

// Writes atomically (temp file + rename). metadata must hold kMetaRecipe and kMetaSeed;
// kMetaVersion is set to this build's AFB_VERSION.
void WriteDataset(const std::string& path, const OfflineDataset& data);

// Hash of every array the dataset holds (keys, shapes and values); stable across runs.
uint64_t ContentHash(const OfflineDataset& data);
// "0123456789abcdef".
std::string HashToHex(uint64_t hash);

// D4RL's rule for files without timeouts (d4rl sequence_dataset, AFG download_datasets_afdt):
// a step counter that restarts at every episode end marks a timeout when it reaches
// max_episode_steps - 1. The reference restarts the counter at 0 and then increments it on the
// same step, so the first episode is max_episode_steps long and later ones one step shorter;
// we reproduce that exactly.
std::vector<uint8_t> SynthesizeTimeouts(const std::vector<uint8_t>& terminals,
                                        int max_episode_steps);

}  // namespace afb::data
