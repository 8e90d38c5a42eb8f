// Planner files: one format for every planner kind (planner_kinds.h), written atomically and
// checksummed by afb::SaveBinaryFile:
//
//   "AFBPLANR" | format version (u32) 2 | payload size | payload | checksum
//   payload = kind (afdt | imi | tt) | task | the kind's part
//
// The kind's part is the kind's own (PlannerKind::write / read): for afdt and imi the AFDT
// architecture, training config, dataset hash, normalisation statistics, RTG target and scale
// and the checkpoints; for tt the AFTT architecture, training config, dataset hash, discretiser
// bins, state std and the checkpoints. A checkpoint is its update count, training and validation
// loss and the weights in the network's parameter layout.
//
// Files of the older layouts, whose kinds' parts are the same, are read as they are (and left
// as they are, so a run's recorded planner_file_hash stays valid): version 1 of "AFBPLANR"
// (afdt, imi: task, then kind) and "AFBTTPLN" version 1 (tt: task alone).
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "algos/planners/afdt_model.h"
#include "algos/planners/afdt_planner.h"
#include "algos/planners/afdt_trainer.h"
#include "algos/planners/aftt_model.h"

namespace afb::planners {

inline constexpr char kPlannerFileMagic[] = "AFBPLANR";
inline constexpr uint32_t kPlannerFileVersion = 2;

// The AFDT / AF-Imitation part of a planner file: architecture and what planning needs besides
// the weights.
struct AfdtPayload {
  AfdtConfig model;
  PlannerStats stats;
};

// The AFTT part: architecture, the token bins (state_dim + 2 dims) and the guiding reward's scale.
struct TtPayload {
  TtConfig model;
  Discretizer disc;
  std::vector<float> state_std;
};

struct PlannerFile {
  std::string kind;                              // afdt | imi | tt: the header's
  std::string task;                              // "maze2d-medium"
  std::string train_config;                      // the kind's training config, Describe()
  uint64_t dataset_hash = 0;                     // ActionFreeView::content_hash()
  std::variant<AfdtPayload, TtPayload> payload;  // the kind's (PlannerKind::write / read)
  std::vector<Checkpoint> checkpoints;

  // The kind's payload; another one is an internal error.
  const AfdtPayload& afdt() const;
  const TtPayload& tt() const;
};

// Writes `file` at `path` (atomically), its part written by its kind.
void SavePlannerFile(const std::string& path, const PlannerFile& file);

// Reads the planner file at `path`, its part read by the kind its header names. `kind` (empty:
// any) is the kind the caller wants: a file of another kind is an afb::Error naming both, as is
// a file that is not a planner file, one of a format version this build does not read, a
// truncated or damaged one, each in one line naming the file.
PlannerFile LoadPlannerFile(const std::string& path, const std::string& kind);

}  // namespace afb::planners
