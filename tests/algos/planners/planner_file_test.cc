// The planner file (planner_file.h): one format for every kind, a round trip of each, and a
// file that cannot be read (another kind, a damaged or truncated header, an unknown format
// version) refused in one line naming the file. Files of the older layouts read back the same.
#include "algos/planners/planner_file.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "algos/nn/serialize.h"
#include "algos/planners/planner_cache.h"
#include "algos/planners/planner_kinds.h"
#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/error.h"

namespace afb::planners {
namespace {

namespace fs = std::filesystem;

std::string TempPath(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("afb_planner_file_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return (dir / name).string();
}

// Two checkpoints of distinct made-up weights for a network of `size` parameters.
std::vector<Checkpoint> Checkpoints(int64_t size) {
  std::vector<Checkpoint> cks(2);
  for (int i = 0; i < 2; ++i) {
    cks[i].update = 10 * (i + 1);
    cks[i].train_loss = 0.5 - 0.1 * i;
    cks[i].valid_loss = 0.6 - 0.2 * i;
    cks[i].params.resize(size_t(size));
    for (int64_t j = 0; j < size; ++j) cks[i].params[j] = 0.001f * float(j % 97) - 0.01f * i;
  }
  return cks;
}

// A small AFDT (use_rtg) or AF-Imitation planner file.
PlannerFile AfdtFile(bool use_rtg) {
  AfdtConfig c;
  c.state_dim = 2;
  c.hidden = 16;
  c.blocks = 1;
  c.heads = 1;
  c.context_len = 4;
  c.max_timestep = 32;
  c.use_rtg = use_rtg;
  PlannerFile f;
  f.kind = use_rtg ? "afdt" : "imi";
  f.task = "toy";
  f.train_config = "afdt training config";
  f.dataset_hash = 0x1234abcd;
  AfdtPayload p;
  p.model = c;
  p.stats = {.state_mean = {0.1f, 0.2f},
             .state_std = {1.1f, 1.2f},
             .delta_mean = {0.01f, 0.02f},
             .delta_std = {0.3f, 0.4f},
             .rtg_target = 42,
             .rtg_scale = 7};
  f.payload = p;
  f.checkpoints = Checkpoints(AfdtNet<float>(c).params().size());
  return f;
}

// A small AFTT planner file.
PlannerFile TtFile() {
  TtConfig c;
  c.state_dim = 2;
  c.bins = 10;
  c.hidden = 16;
  c.layers = 1;
  c.heads = 2;
  c.context_len = 4;
  PlannerFile f;
  f.kind = "tt";
  f.task = "toy";
  f.train_config = "aftt training config";
  f.dataset_hash = 0x5678;
  TtPayload p;
  p.model = c;
  p.disc = Discretizer({-1.f, -2.f, 0.f, -5.f}, {1.f, 2.f, 1.f, 5.f}, c.bins);
  p.state_std = {0.5f, 0.25f};
  f.payload = p;
  f.checkpoints = Checkpoints(TtNet<float>(c).params().size());
  return f;
}

void ExpectSame(const PlannerFile& a, const PlannerFile& b) {
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.task, b.task);
  EXPECT_EQ(a.train_config, b.train_config);
  EXPECT_EQ(a.dataset_hash, b.dataset_hash);
  ASSERT_EQ(a.payload.index(), b.payload.index());
  if (a.kind == "tt") {
    EXPECT_EQ(a.tt().model.Describe(), b.tt().model.Describe());
    EXPECT_EQ(a.tt().disc.lo(), b.tt().disc.lo());
    EXPECT_EQ(a.tt().disc.hi(), b.tt().disc.hi());
    EXPECT_EQ(a.tt().state_std, b.tt().state_std);
  } else {
    EXPECT_EQ(a.afdt().model.Describe(), b.afdt().model.Describe());
    EXPECT_EQ(a.afdt().stats.state_mean, b.afdt().stats.state_mean);
    EXPECT_EQ(a.afdt().stats.state_std, b.afdt().stats.state_std);
    EXPECT_EQ(a.afdt().stats.delta_mean, b.afdt().stats.delta_mean);
    EXPECT_EQ(a.afdt().stats.delta_std, b.afdt().stats.delta_std);
    EXPECT_EQ(a.afdt().stats.rtg_target, b.afdt().stats.rtg_target);
    EXPECT_EQ(a.afdt().stats.rtg_scale, b.afdt().stats.rtg_scale);
  }
  ASSERT_EQ(a.checkpoints.size(), b.checkpoints.size());
  for (size_t i = 0; i < a.checkpoints.size(); ++i) {
    EXPECT_EQ(a.checkpoints[i].update, b.checkpoints[i].update);
    EXPECT_EQ(a.checkpoints[i].train_loss, b.checkpoints[i].train_loss);
    EXPECT_EQ(a.checkpoints[i].valid_loss, b.checkpoints[i].valid_loss);
    EXPECT_EQ(a.checkpoints[i].params, b.checkpoints[i].params);
  }
}

// The error LoadPlannerFile gives: one line naming the file, ending "(<file>)" as afbench's
// error lines do.
std::string LoadError(const std::string& path, const std::string& kind) {
  try {
    LoadPlannerFile(path, kind);
  } catch (const InternalError& e) {
    ADD_FAILURE() << "internal error: " << e.what();
    return e.what();
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(what.find(path), std::string::npos) << what;
    return what;
  }
  ADD_FAILURE() << path << " was read";
  return "";
}

bool EndsWithFile(const std::string& what, const std::string& path) {
  const std::string tail = "(" + path + ")";
  return what.size() >= tail.size() &&
         what.compare(what.size() - tail.size(), tail.size(), tail) == 0;
}

TEST(PlannerFileTest, EveryKindRoundTripsAndMakesItsPlanner) {
  for (const PlannerFile& f : {AfdtFile(true), AfdtFile(false), TtFile()}) {
    const std::string path = TempPath(f.kind + ".afb");
    SavePlannerFile(path, f);
    EXPECT_EQ(ReadFile(path).substr(0, 8), "AFBPLANR") << f.kind;
    const PlannerFile g = LoadPlannerFile(path, f.kind);
    ExpectSame(f, g);
    ExpectSame(f, LoadPlannerFile(path, ""));  // any kind
    PlannerLoadOptions o;
    o.tt.search.horizon = 1;  // the small model's window is 4 transitions
    o.tt.search.replan_every = 1;
    const auto planner = MakePlanner(g, SelectCheckpoint(g), o);
    EXPECT_EQ(planner->kind(), f.kind);
    EXPECT_EQ(planner->obs_dim(), 2);
  }
}

TEST(PlannerFileTest, AFileOfAnotherKindIsRefusedInOneLine) {
  const std::vector<PlannerFile> files = {AfdtFile(true), AfdtFile(false), TtFile()};
  for (const PlannerFile& f : files) {
    const std::string path = TempPath(f.kind + "-as-other.afb");
    SavePlannerFile(path, f);
    for (const PlannerKind& other : PlannerKinds()) {
      if (other.name == f.kind) continue;
      const std::string what = LoadError(path, other.name);
      EXPECT_NE(what.find(fmt::format("a {} planner file, not the {} planner asked for", f.kind,
                                      other.name)),
                std::string::npos)
          << what;
      EXPECT_TRUE(EndsWithFile(what, path)) << what;
    }
  }
}

TEST(PlannerFileTest, ADamagedOrUnknownHeaderIsRefusedInOneLine) {
  const std::string good = TempPath("good.afb");
  SavePlannerFile(good, AfdtFile(true));
  const std::string bytes = ReadFile(good);
  const std::string path = TempPath("bad.afb");
  struct Case {
    std::string name, bytes, expect;
    bool contract_form;  // "<what> (<file>)"
  };
  std::string version3 = bytes;
  version3[8] = 3;
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x5a;
  const std::vector<Case> cases = {
      {"empty", "", "not a planner file: 0 bytes, shorter than its header", true},
      {"cut in the header", bytes.substr(0, 10), "not a planner file: 10 bytes", true},
      {"another magic", "\x01\nNOTPLN" + bytes.substr(8),
       "not a planner file: it starts with '??NOTPLN', a planner file with 'AFBPLANR'", true},
      {"a newer version", version3,
       "planner file format version 3 is not one this afbench reads (1 to 2)", true},
      {"truncated", bytes.substr(0, bytes.size() - 100), "truncated planner file", false},
      {"a flipped byte", flipped, "corrupted planner file (checksum mismatch)", false},
  };
  for (const Case& c : cases) {
    WriteFileAtomic(path, c.bytes);
    const std::string what = LoadError(path, "afdt");
    EXPECT_NE(what.find(c.expect), std::string::npos) << c.name << ": " << what;
    if (c.contract_form) {
      EXPECT_TRUE(EndsWithFile(what, path)) << c.name << ": " << what;
    }
  }
  // a header naming a kind this build does not have
  BinaryWriter w;
  w.PutString("zz");
  w.PutString("toy");
  SaveBinaryFile(path, kPlannerFileMagic, kPlannerFileVersion, w.bytes());
  const std::string what = LoadError(path, "");
  EXPECT_NE(what.find("corrupt planner file: its kind 'zz' is none of this afbench's"),
            std::string::npos)
      << what;
  EXPECT_TRUE(EndsWithFile(what, path)) << what;
}

// --- the older layouts, as afbench wrote them before one format held every kind ---

// AFDT and AF-Imitation: "AFBPLANR" version 1, payload task, kind, architecture, training
// config, dataset hash, statistics, RTG target and scale, checkpoints.
void SaveOlderAfdtFile(const std::string& path, const PlannerFile& f) {
  const AfdtPayload& p = f.afdt();
  BinaryWriter w;
  w.PutString(f.task);
  w.PutString(f.kind);
  for (int v : {p.model.state_dim, p.model.hidden, p.model.blocks, p.model.heads,
                p.model.context_len, p.model.max_timestep})
    w.Put<int32_t>(v);
  w.Put<double>(p.model.dropout);
  w.Put<uint8_t>(p.model.use_rtg);
  w.PutString(f.train_config);
  w.Put<uint64_t>(f.dataset_hash);
  for (const auto* v :
       {&p.stats.state_mean, &p.stats.state_std, &p.stats.delta_mean, &p.stats.delta_std})
    w.PutVector(*v);
  w.Put<double>(p.stats.rtg_target);
  w.Put<double>(p.stats.rtg_scale);
  AfdtNet<float> net(p.model);
  w.Put<uint64_t>(f.checkpoints.size());
  for (const Checkpoint& c : f.checkpoints) {
    w.Put<int64_t>(c.update);
    w.Put<double>(c.train_loss);
    w.Put<double>(c.valid_loss);
    std::copy(c.params.begin(), c.params.end(), net.params().params());
    nn::WriteParams(net.params(), &w);
  }
  SaveBinaryFile(path, "AFBPLANR", 1, w.bytes());
}

// AFTT: "AFBTTPLN" version 1, payload task, architecture, training config, dataset hash, bins,
// state std, checkpoints.
void SaveOlderTtFile(const std::string& path, const PlannerFile& f) {
  const TtPayload& p = f.tt();
  BinaryWriter w;
  w.PutString(f.task);
  for (int v : {p.model.state_dim, p.model.bins, p.model.hidden, p.model.layers, p.model.heads,
                p.model.context_len})
    w.Put<int32_t>(v);
  w.Put<double>(p.model.dropout);
  w.PutString(f.train_config);
  w.Put<uint64_t>(f.dataset_hash);
  w.PutVector(p.disc.lo());
  w.PutVector(p.disc.hi());
  w.PutVector(p.state_std);
  TtNet<float> net(p.model);
  w.Put<uint64_t>(f.checkpoints.size());
  for (const Checkpoint& c : f.checkpoints) {
    w.Put<int64_t>(c.update);
    w.Put<double>(c.train_loss);
    w.Put<double>(c.valid_loss);
    std::copy(c.params.begin(), c.params.end(), net.params().params());
    nn::WriteParams(net.params(), &w);
  }
  SaveBinaryFile(path, "AFBTTPLN", 1, w.bytes());
}

TEST(PlannerFileTest, FilesOfTheOlderLayoutsReadBackTheSame) {
  for (const PlannerFile& f : {AfdtFile(true), AfdtFile(false), TtFile()}) {
    const std::string path = TempPath(f.kind + "-older.afb");
    if (f.kind == "tt")
      SaveOlderTtFile(path, f);
    else
      SaveOlderAfdtFile(path, f);
    const std::string before = ReadFile(path);
    ExpectSame(f, LoadPlannerFile(path, f.kind));
    EXPECT_EQ(ReadFile(path), before) << "the file is left as it is";
    for (const PlannerKind& other : PlannerKinds()) {
      if (other.name != f.kind) {
        EXPECT_NE(LoadError(path, other.name).find("planner asked for"), std::string::npos);
      }
    }
  }
  // version 2 of the AFTT files' old magic was never written
  const std::string path = TempPath("tt-older-v2.afb");
  SaveBinaryFile(path, "AFBTTPLN", 2, "x");
  EXPECT_NE(LoadError(path, "tt").find("format version 2 is not one this afbench reads (1 to 1)"),
            std::string::npos);
}

}  // namespace
}  // namespace afb::planners
