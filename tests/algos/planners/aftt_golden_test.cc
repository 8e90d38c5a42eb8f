// TtPlanner golden plans: fixed weights, inputs and seeds give the recorded tokens, goals and
// scores bit for bit (tests/golden/aftt_plans.txt), at 1 and 2 threads and for any column
// grouping. The file pins the search's arithmetic: a faster kernel must sum in the same order.
//
// To record the file again (only when the plans are meant to change):
//   AFB_WRITE_GOLDEN=1 build/release/tests/algos/planners/aftt_test \
//       --gtest_filter='TtPlannerGolden*'
#include <gtest/gtest.h>

#include <bit>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "algos/planners/aftt_planner.h"

namespace afb::planners {
namespace {

const char* kGoldenPath = AFB_SOURCE_DIR "/tests/golden/aftt_plans.txt";

// A random model at the locomotion size (17 dims, 4 layers x 128, 100 bins in [-2, 2]).
std::shared_ptr<const TtNet<float>> GoldenNet() {
  static const auto net = [] {
    TtConfig c;
    c.state_dim = 17;
    auto n = std::make_shared<TtNet<float>>(c);
    n->Init(3);
    Rng rng(4);
    auto& ps = n->params();
    for (int64_t i = 0; i < ps.size(); ++i) ps.params()[i] += float(0.3 * rng.Normal());
    return n;
  }();
  return net;
}

Discretizer GoldenDisc() {
  return Discretizer(std::vector<float>(19, -2.f), std::vector(19, 2.f), 100);
}

struct GoldenCase {
  const char* name;
  int beam, expansion, horizon, context, replan, top_k, envs, steps;
};

// The paper's search at 1 and 3 envs, and the quick preset's shape.
constexpr GoldenCase kCases[] = {
    {"paper-n1", 32, 2, 5, -1, 1, 10, 1, 3},
    {"paper-n3", 32, 2, 5, -1, 1, 10, 3, 2},
    {"quick-n2", 4, 1, 2, 2, 2, 10, 2, 5},
};

// One line per (step, env): the prefix, the best plan, the goal's bits and the best score's.
std::vector<std::string> RunCase(const GoldenCase& g, int threads, int groups) {
  TtPlannerOptions o;
  o.search.beam_width = g.beam;
  o.search.expansion = g.expansion;
  o.search.horizon = g.horizon;
  o.search.context_transitions = g.context;
  o.search.replan_every = g.replan;
  o.search.top_k_state = g.top_k;
  o.seed = 17;
  o.threads = threads;
  o.groups = groups;
  TtPlanner p(GoldenNet(), GoldenDisc(), std::vector<float>(17, 1.f), o);
  const int N = g.envs, D = 17;
  p.Allocate(N);
  Rng rng(23);
  std::vector<float> obs(size_t(D) * N), goal(obs.size()), reward(N);
  std::vector<std::string> lines;
  for (int step = 0; step < g.steps; ++step) {
    for (float& x : obs) x = float(rng.Uniform(-1.5, 1.5));
    p.Plan(obs.data(), goal.data());
    for (int e = 0; e < N; ++e) {
      std::ostringstream s;
      s << g.name << " step " << step << " env " << e << " prefix";
      for (int32_t t : p.LastPrefix(e)) s << ' ' << t;
      s << " plan";
      for (int32_t t : p.LastBestPlan(e)) s << ' ' << t;
      s << " goal";
      for (int d = 0; d < D; ++d) s << ' ' << std::hex << std::bit_cast<uint32_t>(goal[e * D + d]);
      s << " score " << std::hex << std::bit_cast<uint64_t>(p.LastBestScore(e));
      lines.push_back(s.str());
    }
    for (float& r : reward) r = float(rng.Uniform(-1, 1));
    p.Observe(obs.data(), reward.data());
  }
  return lines;
}

std::vector<std::string> ReadGolden() {
  std::ifstream in(kGoldenPath);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);)
    if (!l.empty() && l[0] != '#') lines.push_back(l);
  return lines;
}

TEST(TtPlannerGoldenTest, PlansEqualTheRecordedOnes) {
  std::vector<std::string> all;
  for (const GoldenCase& g : kCases) {
    const std::vector<std::string> l = RunCase(g, 1, /*groups=*/0);
    all.insert(all.end(), l.begin(), l.end());
  }
  if (std::getenv("AFB_WRITE_GOLDEN")) {
    std::ofstream out(kGoldenPath);
    out << "# TtPlanner plans of tests/algos/planners/aftt_golden_test.cc: per case, step and env\n"
           "# the prefix tokens, the best plan's tokens, the goal (fp32 bits) and the best score\n"
           "# (double bits)\n";
    for (const std::string& l : all) out << l << '\n';
    GTEST_SKIP() << "wrote " << kGoldenPath;
  }
  const std::vector<std::string> want = ReadGolden();
  ASSERT_EQ(want.size(), all.size()) << kGoldenPath;
  for (size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i], want[i]) << "line " << i;
}

// The same plans at 2 threads and with the columns cut into 2 or 4 groups.
TEST(TtPlannerGoldenTest, PlansDoNotDependOnThreadsOrGroups) {
  const std::vector<std::string> want = ReadGolden();
  size_t next = 0;
  for (const GoldenCase& g : kCases) {
    const size_t n = size_t(g.steps) * g.envs;
    ASSERT_LE(next + n, want.size()) << kGoldenPath;
    const std::vector<std::string> ref(want.begin() + next, want.begin() + next + n);
    next += n;
    // (threads, groups): 2 threads as a run sets them, and groupings that cut one env's
    // candidates at other places (1 thread, default groups: the test above)
    for (const auto [threads, groups] : {std::pair{2, 0}, std::pair{2, 2}, std::pair{1, 4}})
      EXPECT_EQ(RunCase(g, threads, groups), ref)
          << g.name << " threads " << threads << " groups " << groups;
  }
}

}  // namespace
}  // namespace afb::planners
