#include "reports/claims.h"

#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <functional>

#include "core/atomic_file.h"
#include "core/error.h"
#include "reports/run_folders.h"
#include "tests/reports/run_fixture.h"

namespace afb::reports {
namespace {

namespace fs = std::filesystem;
using testing::FreshDir;
using testing::WriteRun;

// A value of one seed at one env step.
using SeedCurve = std::function<double(int seed, int64_t step)>;

// `seeds` runs (seeds 0 to seeds - 1) of `method` on `task` under root/<task>/<method>/seed-<k>,
// evaluated every `every` env steps to `steps`.
void WriteSeeds(const std::string& root, const std::string& task, const std::string& method,
                int seeds, int64_t steps, int64_t every, const SeedCurve& ret,
                const SeedCurve& success = {}) {
  std::string slug;
  for (char c : method)
    slug += std::isalnum(static_cast<unsigned char>(c)) ? char(std::tolower(c)) : '-';
  for (int seed = 0; seed < seeds; ++seed) {
    testing::FakeRun run{task,  method, seed,
                         steps, every,  [=](int64_t step) { return ret(seed, step); }};
    if (success) run.success = [=](int64_t step) { return success(seed, step); };
    WriteRun(fmt::format("{}/{}/{}/seed-{}", root, task, slug, seed), run);
  }
}

// Every seed `base + spread * seed` at every evaluation.
SeedCurve Flat(double base, double spread) {
  return [=](int seed, int64_t) { return base + spread * seed; };
}

std::string Claims(const std::string& root, int last_k = 3) {
  ReportOptions o;
  o.last_k = last_k;
  return ClaimsMarkdown(LoadRunFolders(FindRunFolders({root})), o);
}

// The section of claim `k` in a claims.md.
std::string ClaimSection(const std::string& md, int k) {
  const size_t a = md.find(fmt::format("## Claim {}:", k));
  const size_t b = md.find(fmt::format("## Claim {}:", k + 1));
  return a == std::string::npos ? "" : md.substr(a, b == std::string::npos ? b : b - a);
}

// The table row of `section` that starts with "| <task> | <test start>".
std::string Row(const std::string& section, const std::string& start) {
  const size_t a = section.find("| " + start);
  return a == std::string::npos ? "" : section.substr(a, section.find('\n', a) - a);
}

constexpr int64_t k100k = 100'000, k250k = 250'000, k500k = 500'000, k1M = 1'000'000;

// Claim 1 (halfcheetah, 500k): the last evaluations at or before 500k decide, whatever comes
// after; AF-Guide ahead of SAC supported on medium, contradicted on medium-replay, not resolved on
// medium-expert, against SAC's medium runs shared with the other two.
TEST(ClaimsTest, HalfcheetahAheadAtFiveHundredThousandSteps) {
  const std::string root = FreshDir("claims_hc");
  // After 500k SAC overtakes: a report that read past the budget would contradict the claim.
  WriteSeeds(root, "halfcheetah-medium", "SAC", 3, 600'000, k100k,
             [](int seed, int64_t step) { return step <= k500k ? 4000 + 100 * seed : 9000; });
  WriteSeeds(root, "halfcheetah-medium", "AF-Guide", 3, 600'000, k100k,
             [](int seed, int64_t step) { return step <= k500k ? 6000 + 100 * seed : 0; });
  WriteSeeds(root, "halfcheetah-medium-replay", "AF-Guide", 3, k500k, k100k, Flat(3000, 100));
  WriteSeeds(root, "halfcheetah-medium-expert", "AF-Guide", 3, k500k, k100k, Flat(4000, 300));
  const std::string claim1 = ClaimSection(Claims(root), 1);
  const std::string medium = Row(claim1, "halfcheetah-medium | ");
  // Each side's mean with its t interval (scipy: 6100 ± t.ppf(0.975, 2) · 100 / sqrt(3)), the
  // Welch interval of the difference (df 4: 2000 ± 2.7764 · 100 · sqrt(2/3)).
  EXPECT_NE(medium.find("| final at 500k: AF-Guide ahead of SAC | AF-Guide: return 6100.0 "
                        "[5851.6, 6348.4] · score 51.4 [49.4, 53.4] (3 seeds) | SAC: return "
                        "4100.0 [3851.6, 4348.4] · score 35.3 [33.3, 37.3] (3 seeds) | score "
                        "+16.1 [+14.3, +17.9] · return +2000.0 [+1773.3, +2226.7] | "
                        "**supported** | paper: return 6000 against SAC's 4000 at 500k (text) |"),
            std::string::npos)
      << claim1;
  const std::string replay = Row(claim1, "halfcheetah-medium-replay | ");
  EXPECT_NE(replay.find("SAC: return 4100.0 [3851.6, 4348.4] · score 35.3 [33.3, 37.3] (3 seeds; "
                        "shared: the runs of halfcheetah-medium)"),
            std::string::npos)
      << replay;
  EXPECT_NE(replay.find("| **contradicted** |"), std::string::npos) << replay;
  const std::string expert = Row(claim1, "halfcheetah-medium-expert | ");
  EXPECT_NE(expert.find("| *not resolved at 3 + 3 seeds* (mean difference in the claimed "
                        "direction) |"),
            std::string::npos)
      << expert;
  EXPECT_NE(claim1.find("1 of 3 row(s) support it, 1 contradicted, 1 not resolved, 0 short of the "
                        "budget."),
            std::string::npos)
      << claim1;
  fs::remove_all(root);
}

// Claim 2 (walker2d, 1M): AF-Guide behind SAC at 500k, ahead at 1M, behind after: the verdict is
// the one at 1M.
TEST(ClaimsTest, WalkerAheadAtOneMillionSteps) {
  const std::string root = FreshDir("claims_walker");
  WriteSeeds(root, "walker2d-medium", "SAC", 3, 1'250'000, k250k,
             [](int seed, int64_t step) { return step <= k1M ? 2000 + 100 * seed : 9000; });
  WriteSeeds(root, "walker2d-medium", "AF-Guide", 3, 1'250'000, k250k, [](int seed, int64_t step) {
    return step <= k500k ? 1000 : step <= k1M ? 3000 + 100 * seed : 0;
  });
  const std::string claim2 = ClaimSection(Claims(root, /*last_k=*/1), 2);
  const std::string row = Row(claim2, "walker2d-medium | ");
  EXPECT_NE(row.find("| final at 1M: AF-Guide ahead of SAC | AF-Guide: return 3100.0 [2851.6, "
                     "3348.4]"),
            std::string::npos)
      << claim2;
  EXPECT_NE(row.find("SAC: return 2100.0 [1851.6, 2348.4]"), std::string::npos) << row;
  EXPECT_NE(row.find("return +1000.0 [+773.3, +1226.7] | **supported** | paper: return 3000 "
                     "against SAC's 2000 at 1M (text) |"),
            std::string::npos)
      << row;
  // One seed stopped short of the budget: left out, named, the verdict on the other two.
  WriteRun(root + "/walker2d-medium/af-guide/seed-2",
           {"walker2d-medium", "AF-Guide", 2, 750'000, k250k, [](int64_t) { return 0.0; }});
  const std::string part = Row(ClaimSection(Claims(root, 1), 2), "walker2d-medium | final");
  EXPECT_NE(part.find("AF-Guide: return 3050.0 [2414.7, 3685.3] · score 66.4 [52.6, 80.2] (2 "
                      "seeds; left out, short of the budget: seed 2 at 750k) |"),
            std::string::npos)
      << part;
  // Welch at 2 + 3 seeds (scipy: df 2.882, 950 ± t.ppf(0.975, df) · 76.38 = [701.2, 1198.8])
  EXPECT_NE(part.find("· return +950.0 [+701.2, +1198.8] | **supported** |"), std::string::npos)
      << part;
  // No seed at the budget: no verdict, and how far the runs are.
  WriteSeeds(root, "walker2d-medium", "AF-Guide", 3, 750'000, k250k, Flat(3000, 100));
  const std::string claim2_short = ClaimSection(Claims(root, 1), 2);
  const std::string short_row = Row(claim2_short, "walker2d-medium | final");
  EXPECT_NE(short_row.find("| AF-Guide: no seed at 1M yet (3 seeds, the furthest at 750k) | SAC: "
                           "return 2100.0 [1851.6, 2348.4] · score 45.7 [40.3, 51.1] (3 seeds) | "
                           "— | *runs at 750k of 1M steps* | paper: return 3000"),
            std::string::npos)
      << short_row;
  EXPECT_NE(claim2_short.find("0 of 1 row(s) support it, 0 contradicted, 0 not resolved, 1 short "
                              "of the budget."),
            std::string::npos)
      << claim2_short;
  EXPECT_NE(
      Claims(root, 1).find("| 2. walker2d: AF-Guide ahead of SAC at 1M | 1 | 0 | 0 | 0 | 1 |"),
      std::string::npos);
  fs::remove_all(root);
}

// Claim 3 (hopper, maze2d-medium, maze2d-large): "similar final" within ±10 points of SAC's
// score, "converges faster" by AUC; each verdict in turn.
TEST(ClaimsTest, SimilarFinalAndFasterByAuc) {
  const std::string root = FreshDir("claims_similar");
  // hopper-medium: both reach 3000; AF-Guide by 200k, SAC by 300k.
  auto ramp = [](int64_t by) {
    return [by](int seed, int64_t step) {
      return 3000.0 * std::min<double>(1, double(step) / by) + 10 * seed;
    };
  };
  WriteSeeds(root, "hopper-medium", "SAC", 4, k500k, k100k, ramp(300'000));
  WriteSeeds(root, "hopper-medium", "AF-Guide", 4, k500k, k100k, ramp(200'000));
  // maze2d-medium: AF-Guide far ahead at the end; maze2d-large: the same spread-out scores.
  WriteSeeds(root, "maze2d-medium", "SAC", 3, k500k, k100k, Flat(100, 10));
  WriteSeeds(root, "maze2d-medium", "AF-Guide", 3, k500k, k100k, Flat(200, 10));
  WriteSeeds(root, "maze2d-large", "SAC", 4, k500k, k100k, Flat(100, 50));
  WriteSeeds(root, "maze2d-large", "AF-Guide", 4, k500k, k100k,
             [](int seed, int64_t) { return 100 + 50 * (3 - seed); });
  const std::string claim3 = ClaimSection(Claims(root), 3);
  const std::string hopper_final =
      Row(claim3, "hopper-medium | final at 500k: AF-Guide within ±10 points of SAC |");
  EXPECT_NE(hopper_final.find("| **supported** (interval inside ±10.0) | paper: figure 3, read off "
                              "the plot |"),
            std::string::npos)
      << claim3;
  const std::string hopper_auc = Row(claim3, "hopper-medium | AUC to 500k: AF-Guide ahead of SAC");
  EXPECT_NE(hopper_auc.find("AF-Guide: AUC of return 2827.5 [2807.0, 2848.0] · AUC of score"),
            std::string::npos)
      << hopper_auc;
  EXPECT_NE(hopper_auc.find("SAC: AUC of return 2515.0 [2494.5, 2535.5]"), std::string::npos)
      << hopper_auc;
  EXPECT_NE(hopper_auc.find("| **supported** |"), std::string::npos) << hopper_auc;
  EXPECT_NE(Row(claim3, "maze2d-medium | final")
                .find("**contradicted** (AF-Guide better by more than ±10.0)"),
            std::string::npos)
      << claim3;
  EXPECT_NE(Row(claim3, "maze2d-medium | AUC").find("**supported**"), std::string::npos) << claim3;
  EXPECT_NE(Row(claim3, "maze2d-large | final")
                .find("*not resolved at 4 + 4 seeds* (interval leaves ±10.0)"),
            std::string::npos)
      << claim3;
  EXPECT_NE(Row(claim3, "maze2d-large | AUC").find("*not resolved at 4 + 4 seeds* (no difference)"),
            std::string::npos)
      << claim3;
  EXPECT_NE(claim3.find("3 of 6 row(s) support it, 1 contradicted, 2 not resolved, 0 short of the "
                        "budget."),
            std::string::npos)
      << claim3;
  fs::remove_all(root);
}

// The equivalence rule of "within ±10 points" at its edges: AF-Guide's score on each hopper
// dataset is SAC's (shared from hopper-medium) plus a fixed offset, with per-seed spreads of 1
// score point on both sides, so that every interval is the offset ± 2.7764 · sqrt(2/3) = ± 2.27.
TEST(ClaimsTest, WithinMarginVerdictAtItsEdges) {
  const std::string root = FreshDir("claims_margin");
  const TaskSpec& hopper = FindTask("hopper-medium");
  const double point = (hopper.ref_max - hopper.ref_min) / 100;  // one score point as a return
  WriteSeeds(root, "hopper-medium", "SAC", 3, k500k, k100k, Flat(2000, point));
  auto offset = [&](double points) { return Flat(2000 + points * point, point); };
  // +0 (inside), +7 (excludes 0, still inside), +9 (leaves the margin), -13 (wholly outside)
  WriteSeeds(root, "hopper-medium", "AF-Guide", 3, k500k, k100k, offset(0));
  WriteSeeds(root, "hopper-medium-replay", "AF-Guide", 3, k500k, k100k, offset(7));
  WriteSeeds(root, "hopper-medium-expert", "AF-Guide", 3, k500k, k100k, offset(9));
  WriteSeeds(root, "maze2d-medium", "SAC", 3, k500k, k100k, Flat(150, 2.6426));
  WriteSeeds(root, "maze2d-medium", "AF-Guide", 3, k500k, k100k, Flat(150 - 13 * 2.6426, 2.6426));
  const std::string claim3 = ClaimSection(Claims(root), 3);
  auto verdict = [&](const std::string& task) {
    const std::string row = Row(claim3, task + " | final at 500k: AF-Guide within ±10 points");
    const size_t end = row.find(" | paper:");
    return row.substr(row.rfind(" | ", end - 1) + 3, end - row.rfind(" | ", end - 1) - 3);
  };
  EXPECT_EQ(verdict("hopper-medium"), "**supported** (interval inside ±10.0)") << claim3;
  EXPECT_NE(Row(claim3, "hopper-medium | final").find("score +0.0 [-2.3, +2.3]"), std::string::npos)
      << claim3;
  EXPECT_EQ(verdict("hopper-medium-replay"), "**supported** (interval inside ±10.0)") << claim3;
  EXPECT_NE(Row(claim3, "hopper-medium-replay | final").find("score +7.0 [+4.7, +9.3]"),
            std::string::npos)
      << claim3;
  EXPECT_EQ(verdict("hopper-medium-expert"),
            "*not resolved at 3 + 3 seeds* (interval leaves ±10.0)")
      << claim3;
  EXPECT_EQ(verdict("maze2d-medium"), "**contradicted** (AF-Guide worse by more than ±10.0)")
      << claim3;
  // "ahead" on the same runs: +7 and +9 exclude 0, +0 does not, -13 lies below it
  auto auc = [&](const std::string& task) { return Row(claim3, task + " | AUC to 500k"); };
  EXPECT_NE(auc("hopper-medium").find("*not resolved at 3 + 3 seeds* (no difference)"),
            std::string::npos)
      << claim3;
  EXPECT_NE(auc("hopper-medium-replay").find("| **supported** |"), std::string::npos) << claim3;
  EXPECT_NE(auc("maze2d-medium").find("| **contradicted** |"), std::string::npos) << claim3;
  fs::remove_all(root);
}

// Claim 5: AF-Guide on each other dataset of an env within ±10 points of it on the first
// (medium).
TEST(ClaimsTest, DatasetsOfOneEnvCompareAgainstTheFirst) {
  const std::string root = FreshDir("claims_datasets");
  WriteSeeds(root, "halfcheetah-medium", "AF-Guide", 3, k500k, k100k, Flat(6000, 100));
  WriteSeeds(root, "halfcheetah-medium-replay", "AF-Guide", 3, k500k, k100k, Flat(6050, 100));
  WriteSeeds(root, "halfcheetah-medium-expert", "AF-Guide", 3, k500k, k100k, Flat(9000, 100));
  WriteSeeds(root, "walker2d-medium-replay", "AF-Guide", 1, k1M, k250k, Flat(3000, 0));
  const std::string claim5 = ClaimSection(Claims(root), 5);
  EXPECT_NE(Row(claim5,
                "halfcheetah-medium-replay vs halfcheetah-medium | final at 500k: "
                "AF-Guide on halfcheetah-medium-replay within ±10 points of AF-Guide on "
                "halfcheetah-medium |")
                .find("| score +0.4 [-1.4, +2.2] · return +50.0 [-176.7, +276.7] | **supported** "
                      "(interval inside ±10.0) |"),
            std::string::npos)
      << claim5;
  EXPECT_NE(Row(claim5, "halfcheetah-medium-expert vs halfcheetah-medium")
                .find("**contradicted** (AF-Guide on halfcheetah-medium-expert better by more "
                      "than ±10.0)"),
            std::string::npos)
      << claim5;
  EXPECT_EQ(Row(claim5, "halfcheetah-medium vs"), "");    // the reference itself
  EXPECT_EQ(claim5.find("walker2d"), std::string::npos);  // one dataset only: nothing to compare
  EXPECT_NE(claim5.find("1 of 2 row(s) support it, 1 contradicted, 0 not resolved, 0 short of the "
                        "budget."),
            std::string::npos)
      << claim5;
  fs::remove_all(root);
}

// Claims 6 and 7: AF-Guide[SAC] like SAC on maze2d-medium; on halfcheetah-medium and
// walker2d-medium (at 1M) below SAC and below AF-Guide.
TEST(ClaimsTest, GuidingRewardInTheEnvRewardAblation) {
  const std::string root = FreshDir("claims_gsac");
  WriteSeeds(root, "maze2d-medium", "SAC", 3, k500k, k100k, Flat(100, 1));
  WriteSeeds(root, "maze2d-medium", "AF-Guide[SAC]", 3, k500k, k100k, Flat(101, 1));
  WriteSeeds(root, "halfcheetah-medium", "SAC", 3, k500k, k100k, Flat(4000, 100));
  WriteSeeds(root, "halfcheetah-medium", "AF-Guide", 3, k500k, k100k, Flat(6000, 100));
  WriteSeeds(root, "halfcheetah-medium", "AF-Guide[SAC]", 3, k500k, k100k, Flat(1000, 100));
  WriteSeeds(root, "walker2d-medium", "SAC", 3, k1M, k250k, Flat(2000, 100));
  WriteSeeds(root, "walker2d-medium", "AF-Guide", 3, k1M, k250k, Flat(3000, 100));
  WriteSeeds(root, "walker2d-medium", "AF-Guide[SAC]", 3, k1M, k250k, Flat(2500, 100));
  const std::string md = Claims(root);
  const std::string claim6 = ClaimSection(md, 6);
  EXPECT_NE(Row(claim6, "maze2d-medium | final at 500k: AF-Guide[SAC] within ±10 points of SAC |")
                .find("| **supported** (interval inside ±10.0) | paper: figure 4, read off the "
                      "plot |"),
            std::string::npos)
      << claim6;
  const std::string claim7 = ClaimSection(md, 7);
  EXPECT_NE(Row(claim7, "halfcheetah-medium | final at 500k: SAC ahead of AF-Guide[SAC] |")
                .find("**supported**"),
            std::string::npos)
      << claim7;
  EXPECT_NE(Row(claim7, "walker2d-medium | final at 1M: SAC ahead of AF-Guide[SAC] |")
                .find("**contradicted**"),
            std::string::npos)
      << claim7;
  EXPECT_NE(Row(claim7, "walker2d-medium | final at 1M: AF-Guide ahead of AF-Guide[SAC] |")
                .find("**supported**"),
            std::string::npos)
      << claim7;
  EXPECT_NE(claim7.find("3 of 4 row(s) support it, 1 contradicted, 0 not resolved, 0 short of the "
                        "budget."),
            std::string::npos)
      << claim7;
  fs::remove_all(root);
}

// Claims 8 to 10: AF-Guide[Imi] below AF-Guide on walker2d-medium-replay and maze2d-large, close
// to it on halfcheetah-medium-replay, above SAC (shared from halfcheetah-medium).
TEST(ClaimsTest, ImitationPlannerAblation) {
  const std::string root = FreshDir("claims_imi");
  WriteSeeds(root, "walker2d-medium-replay", "AF-Guide", 3, k1M, k250k, Flat(3000, 100));
  WriteSeeds(root, "walker2d-medium-replay", "AF-Guide[Imi]", 3, k1M, k250k, Flat(2000, 100));
  WriteSeeds(root, "maze2d-large", "AF-Guide", 3, k500k, k100k, Flat(200, 10));
  WriteSeeds(root, "maze2d-large", "AF-Guide[Imi]", 3, k500k, k100k, Flat(199, 10));
  WriteSeeds(root, "halfcheetah-medium-replay", "AF-Guide", 3, k500k, k100k, Flat(6010, 100));
  WriteSeeds(root, "halfcheetah-medium-replay", "AF-Guide[Imi]", 3, k500k, k100k, Flat(6000, 100));
  WriteSeeds(root, "halfcheetah-medium", "SAC", 3, k500k, k100k, Flat(4000, 100));
  const std::string md = Claims(root);
  const std::string claim8 = ClaimSection(md, 8);
  EXPECT_NE(Row(claim8, "walker2d-medium-replay | final at 1M: AF-Guide ahead of AF-Guide[Imi]")
                .find("**supported**"),
            std::string::npos)
      << claim8;
  EXPECT_NE(Row(claim8, "maze2d-large")
                .find("*not resolved at 3 + 3 seeds* (mean difference in "
                      "the claimed direction)"),
            std::string::npos)
      << claim8;
  const std::string claim9 = ClaimSection(md, 9);
  EXPECT_NE(Row(claim9,
                "halfcheetah-medium-replay | final at 500k: AF-Guide[Imi] within ±10 points "
                "of AF-Guide |")
                .find("**supported**"),
            std::string::npos)
      << claim9;
  const std::string claim10 = ClaimSection(md, 10);
  const std::string vs_sac = Row(claim10,
                                 "halfcheetah-medium-replay | final at 500k: "
                                 "AF-Guide[Imi] ahead of SAC |");
  EXPECT_NE(vs_sac.find("(3 seeds; shared: the runs of halfcheetah-medium)"), std::string::npos)
      << claim10;
  EXPECT_NE(vs_sac.find("**supported**"), std::string::npos) << vs_sac;
  fs::remove_all(root);
}

// Claim 11 (antmaze, 1M): SAC never reaches the goal, AF-Guide ahead of it in success rate, on
// antmaze-umaze and (with antmaze-umaze's SAC runs) antmaze-umaze-diverse.
TEST(ClaimsTest, AntmazeSuccessAtOneMillionSteps) {
  const std::string root = FreshDir("claims_antmaze");
  // SAC reaches the goal only after the budget.
  auto sac = [](int, int64_t step) { return step <= k1M ? 0.0 : 1.0; };
  WriteSeeds(root, "antmaze-umaze", "SAC", 5, 1'200'000, 200'000, sac, sac);
  const double umaze[] = {0.7, 0.8, 0.9, 0.8, 0.8};
  auto guide = [&](int seed, int64_t) { return umaze[seed]; };
  WriteSeeds(root, "antmaze-umaze", "AF-Guide", 5, k1M, 200'000, guide, guide);
  auto diverse = [](int seed, int64_t) { return 0.5 + 0.05 * seed; };
  WriteSeeds(root, "antmaze-umaze-diverse", "AF-Guide", 5, k1M, 200'000, diverse, diverse);
  const std::string claim11 = ClaimSection(Claims(root, /*last_k=*/1), 11);
  const std::string never =
      Row(claim11, "antmaze-umaze | success at 1M: SAC never reaches the goal |");
  EXPECT_NE(
      never.find("| SAC: success 0.00 [0.00, 0.00] (5 seeds) | — | no second side; SAC's mean "
                 "success 0.00 [0.00, 0.00] | "
                 "**supported** (0 of 5 seeds reached the goal at some evaluation) | paper: SAC "
                 "unable to complete it in 1M steps (text) |"),
      std::string::npos)
      << claim11;
  const std::string ahead = Row(claim11, "antmaze-umaze | success at 1M: AF-Guide ahead of SAC |");
  EXPECT_NE(ahead.find("AF-Guide: success 0.80 [0.71, 0.89] (5 seeds)"), std::string::npos)
      << ahead;
  EXPECT_NE(ahead.find("| success +0.80 [+0.71, +0.89] | **supported** | paper: AF-Guide 80% "
                       "success at 1M (text) |"),
            std::string::npos)
      << ahead;
  const std::string diverse_never =
      Row(claim11, "antmaze-umaze-diverse | success at 1M: SAC never");
  EXPECT_NE(diverse_never.find("(5 seeds; shared: the runs of antmaze-umaze)"), std::string::npos)
      << diverse_never;
  EXPECT_NE(diverse_never.find("**supported**"), std::string::npos) << diverse_never;
  EXPECT_NE(Row(claim11, "antmaze-umaze-diverse | success at 1M: AF-Guide ahead")
                .find("| **supported** | paper: AF-Guide 60% success at 1M (text) |"),
            std::string::npos)
      << claim11;
  EXPECT_NE(claim11.find("4 of 4 row(s) support it, 0 contradicted, 0 not resolved, 0 short of "
                         "the budget."),
            std::string::npos)
      << claim11;

  // One SAC seed reached the goal once, and none at the end: not resolved.
  auto once = [](int seed, int64_t step) { return seed == 0 && step == 400'000 ? 0.1 : 0.0; };
  WriteSeeds(root, "antmaze-umaze", "SAC", 5, k1M, 200'000, once, once);
  EXPECT_NE(Row(ClaimSection(Claims(root, 1), 11), "antmaze-umaze | success at 1M: SAC never")
                .find("*not resolved at 5 seeds* (1 of 5 seeds reached the goal at some "
                      "evaluation)"),
            std::string::npos);
  // Every SAC seed at the goal at the end: contradicted.
  auto late = [](int seed, int64_t step) { return step == k1M ? 0.2 + 0.1 * seed : 0.0; };
  WriteSeeds(root, "antmaze-umaze", "SAC", 5, k1M, 200'000, late, late);
  EXPECT_NE(Row(ClaimSection(Claims(root, 1), 11), "antmaze-umaze | success at 1M: SAC never")
                .find("**contradicted** (5 of 5 seeds reached the goal at some evaluation)"),
            std::string::npos);

  // Success near 1: the t interval, 0.98 ± 0.056, reaches past 1 and is printed clipped to
  // [0, 1] (the difference to [−1, 1]); the verdict is the same.
  WriteSeeds(root, "antmaze-umaze", "SAC", 5, k1M, 200'000, Flat(0, 0), Flat(0, 0));
  const double near_one[] = {1.0, 1.0, 1.0, 1.0, 0.9};
  auto high = [&](int seed, int64_t) { return near_one[seed]; };
  WriteSeeds(root, "antmaze-umaze", "AF-Guide", 5, k1M, 200'000, high, high);
  const std::string clipped =
      Row(ClaimSection(Claims(root, 1), 11), "antmaze-umaze | success at 1M: AF-Guide ahead");
  EXPECT_NE(clipped.find("AF-Guide: success 0.98 [0.92, 1.00] (5 seeds)"), std::string::npos)
      << clipped;
  EXPECT_NE(clipped.find("| success +0.98 [+0.92, +1.00] | **supported** |"), std::string::npos)
      << clipped;
  fs::remove_all(root);
}

// The vocabulary: every claim without runs says so, one seed of a side never gives a verdict,
// and no verdict is "consistent".
TEST(ClaimsTest, UntestedClaimsAndTooFewSeeds) {
  const std::string root = FreshDir("claims_few");
  WriteSeeds(root, "hopper-medium", "SAC", 1, k500k, k100k, Flat(1000, 0));
  WriteSeeds(root, "hopper-medium", "AF-Guide", 3, k500k, k100k, Flat(2000, 10));
  const std::string md = Claims(root);
  EXPECT_NE(ClaimSection(md, 3).find("*not resolved at 3 + 1 seeds* (needs 2 or more seeds of "
                                     "each)"),
            std::string::npos)
      << md;
  EXPECT_NE(ClaimSection(md, 3).find("| SAC: return 1000.0 · score 31.3 (1 seed) | score +31.0 (no "
                                     "interval) · return +1010.0 (no interval) |"),
            std::string::npos)
      << md;
  // An untested claim is one line of the overview and has no section.
  size_t untested = 0;
  for (size_t p = md.find(" | not tested |"); p != std::string::npos;
       p = md.find(" | not tested |", p + 1))
    ++untested;
  EXPECT_EQ(untested, 13u - 2u) << md;  // claims 3 and 4 cover hopper-medium
  EXPECT_EQ(ClaimSection(md, 1), "") << md;
  EXPECT_NE(md.find("| 3. hopper, maze2d-medium, maze2d-large: similar at 500k, AF-Guide faster "
                    "(AUC) | 2 | 0 | 0 | 2 | 0 |"),
            std::string::npos)
      << md;
  // claims 3 and 4 share hopper-medium's AUC row: 3 rows in the overview, 2 distinct tests
  EXPECT_NE(md.find("| 4. locomotion and maze2d: AF-Guide learns faster than SAC (AUC) | 1 | 0 | 0 "
                    "| 1 | 0 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("Distinct tests (a row two claims share counted once): 2, of which 0 "
                    "supported, 0 contradicted, 2 not resolved, 0 short of the budget."),
            std::string::npos)
      << md;
  EXPECT_EQ(md.find("consistent"), std::string::npos) << md;
  EXPECT_NE(md.find("the mean of its last 3 evaluations at or before the budget"),
            std::string::npos);
  fs::remove_all(root);
}

// The three halfcheetah datasets of the first test: claim 1 supported on medium, contradicted on
// medium-replay, not resolved on medium-expert.
void WriteHalfcheetahRuns(const std::string& root) {
  WriteSeeds(root, "halfcheetah-medium", "SAC", 3, k500k, k100k, Flat(4000, 100));
  WriteSeeds(root, "halfcheetah-medium", "AF-Guide", 3, k500k, k100k, Flat(6000, 100));
  WriteSeeds(root, "halfcheetah-medium-replay", "AF-Guide", 3, k500k, k100k, Flat(3000, 100));
  WriteSeeds(root, "halfcheetah-medium-expert", "AF-Guide", 3, k500k, k100k, Flat(4000, 300));
}

std::string ClaimsWithReasons(const std::string& root, const std::string& reasons_json) {
  const std::string file = root + "/reasons.json";
  WriteFileAtomic(file, reasons_json);
  ReportOptions o;
  o.reasons_file = file;
  o.reasons = ReadClaimReasons(file);
  return ClaimsMarkdown(LoadRunFolders(FindRunFolders({root + "/runs"})), o);
}

// A study's reasons print under their claim's table, marked as measured or as a guess, matched
// by claim, task and a piece of the test's name; a contradicted row without a reason says so.
TEST(ClaimsTest, ReasonsUnderTheirRows) {
  const std::string root = FreshDir("claims_reasons");
  WriteHalfcheetahRuns(root + "/runs");
  const std::string md =
      ClaimsWithReasons(root, R"([{"claim": 1, "task": "halfcheetah-medium-expert", "test": "final",
                 "kind": "guess", "reason": "the target caps it"},
                {"claim": 4, "task": "halfcheetah-medium-replay", "test": "AUC",
                 "kind": "measured", "reason": "its planner follows poor data"},
                {"claim": 4, "task": "halfcheetah-medium-replay", "kind": "guess",
                 "reason": "an early policy visits poor states"}])");
  const std::string claim1 = ClaimSection(md, 1);
  EXPECT_NE(claim1.find("Why these rows differ from the paper, as this study found it "
                        "(reasons.json):\n\n"
                        "- halfcheetah-medium-expert, final at 500k: AF-Guide ahead of SAC — *not "
                        "resolved at 3 + 3 seeds* (mean difference in the claimed direction). "
                        "**A guess, not tested:** the target caps it\n"
                        "- halfcheetah-medium-replay, final at 500k: AF-Guide ahead of SAC — "
                        "**contradicted**. *No reason recorded.*\n"),
            std::string::npos)
      << claim1;
  EXPECT_EQ(claim1.find("- halfcheetah-medium, final"), std::string::npos) << claim1;
  const std::string claim4 = ClaimSection(md, 4);
  EXPECT_NE(claim4.find("- halfcheetah-medium-replay, AUC to 500k: AF-Guide ahead of SAC — "
                        "**contradicted**. **Measured:** its planner follows poor data "
                        "**A guess, not tested:** an early policy visits poor states\n"),
            std::string::npos)
      << claim4;
  // Without a reasons file there is no such section.
  const std::string plain = Claims(root + "/runs");
  EXPECT_EQ(plain.find("Why these rows differ"), std::string::npos);
  EXPECT_EQ(plain.find("No reason recorded"), std::string::npos);
  fs::remove_all(root);
}

// A reason that matches no row, and a reasons file that is not one, fail in one line naming the
// file; nothing is guessed.
TEST(ClaimsTest, ReasonsThatMatchNothingOrDoNotParseFail) {
  const std::string root = FreshDir("claims_reasons_bad");
  WriteHalfcheetahRuns(root + "/runs");
  const std::string file = root + "/reasons.json";
  auto error = [&](const std::string& json) {
    try {
      ClaimsWithReasons(root, json);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string at = " (" + file + ")";
  EXPECT_EQ(error(R"([{"claim": 2, "task": "halfcheetah-medium", "kind": "measured",
                      "reason": "x"}])"),
            "reason 1 (claim 2 on halfcheetah-medium) matches no row of this report" + at);
  EXPECT_EQ(
      error(R"([{"claim": 1, "task": "halfcheetah-medium", "test": "AUC",
                      "kind": "measured", "reason": "x"}])"),
      "reason 1 (claim 1 on halfcheetah-medium, test 'AUC') matches no row of this report" + at);
  EXPECT_EQ(error(R"({"claim": 1})"), "not a reasons file: not a JSON array of reasons" + at);
  EXPECT_EQ(error("[1]"), "reason 1 is not a JSON object" + at);
  EXPECT_EQ(error(R"([{"claim": 1, "task": "t", "kind": "measured", "reason": "x", "why": 1}])"),
            "reason 1 has the key 'why'; the keys are claim, task, test, kind, reason" + at);
  EXPECT_EQ(error(R"([{"claim": 0, "task": "t", "kind": "measured", "reason": "x"}])"),
            "reason 1: 'claim' is not a claim number of claims.md, 1 or more" + at);
  EXPECT_EQ(error(R"([{"claim": 1, "kind": "measured", "reason": "x"}])"),
            "reason 1 has no 'task'" + at);
  EXPECT_EQ(error(R"([{"claim": 1, "task": "t", "kind": "likely", "reason": "x"}])"),
            "reason 1: kind 'likely' is neither 'measured' nor 'guess'" + at);
  EXPECT_EQ(error(R"([{"claim": 1, "task": "t", "kind": "guess", "reason": ""}])"),
            "reason 1: 'reason' is not a non-empty string" + at);
  EXPECT_EQ(error("[{\"claim\": 1, \"task\": \"t\", \"kind\": \"guess\", \"reason\": "
                  "\"a\\nb\"}]"),
            "reason 1: the reason holds a line break" + at);
  try {
    ReadClaimReasons(root + "/none.json");
    ADD_FAILURE() << "no error for a missing file";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "no such reasons file (" + root + "/none.json)");
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace afb::reports
