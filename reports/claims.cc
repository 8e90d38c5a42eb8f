#include "reports/claims.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "reports/aggregate.h"
#include "reports/report_common.h"
#include "reports/shared_runs.h"

namespace afb::reports {
namespace {

namespace fs = std::filesystem;

// The env steps the paper states its figures at: 500k, and 1M for walker2d and antmaze.
constexpr int64_t kBudget = 500'000, kLongBudget = 1'000'000;

// "similar": the difference of means within ±10 points of the D4RL normalized score, a tenth of
// the way from the random policy to the expert; on a task without a score, within ±10% of the
// second side's mean return.
constexpr double kSimilarPoints = 10, kSimilarFraction = 0.10;

// What a test compares: the final figure at the budget, the area under the curve up to it, or
// the final success rate.
enum class Quantity { kFinal, kAuc, kSuccess };
// kAhead: `first` ahead of `second`; kSimilar: `first` within the margin of `second`;
// kNeverSucceeds: `first` alone, its success rate 0 at every evaluation up to the budget.
enum class Relation { kAhead, kSimilar, kNeverSucceeds };

struct Test {
  const char* first;
  const char* second;  // "" for kNeverSucceeds
  Relation relation;
  Quantity quantity;
};

// A task a claim covers and the paper's figure for it: one per test, or one for every test.
struct ClaimTask {
  const char* task;  // a task name, or "<prefix>*" for every task it begins
  std::vector<const char*> paper;
};

struct Claim {
  const char* title;  // the overview's line
  const char* quote;  // the paper's words (af-guide.tex)
  std::vector<ClaimTask> tasks;
  std::vector<Test> tests;
  // The second side is `second` on the first dataset in name order of the task's env (medium
  // when it ran), and the rows are the env's other datasets.
  bool across_datasets = false;
};

constexpr const char* kFigure3 = "paper: figure 3, read off the plot";
constexpr const char* kFigure4 = "paper: figure 4, read off the plot";
constexpr const char* kFigure5 = "paper: figure 5, read off the plot";
constexpr const char* kFigure6 = "paper: figure 6, read off the plot";

const std::vector<Claim>& PaperClaims() {
  static const std::vector<Claim> claims = {
      {"halfcheetah: AF-Guide ahead of SAC at 500k",
       "In Halfcheetah, AF-Guide demonstrates a significant improvement of 50% at 500k steps, "
       "with an achieved performance of 6000 compared to the 4000 achieved by SAC alone (all "
       "three datasets)",
       {{"halfcheetah-medium", {"paper: return 6000 against SAC's 4000 at 500k (text)"}},
        {"halfcheetah-medium-replay", {"paper: return 6000 against SAC's 4000 at 500k (text)"}},
        {"halfcheetah-medium-expert", {"paper: return 6000 against SAC's 4000 at 500k (text)"}}},
       {{"AF-Guide", "SAC", Relation::kAhead, Quantity::kFinal}}},
      {"walker2d: AF-Guide ahead of SAC at 1M",
       "In Walker2d, AF-Guide improves the performance by 50% at 1M steps, from 2000 to 3000 "
       "(all three datasets)",
       {{"walker2d-medium", {"paper: return 3000 against SAC's 2000 at 1M (text)"}},
        {"walker2d-medium-replay", {"paper: return 3000 against SAC's 2000 at 1M (text)"}},
        {"walker2d-medium-expert", {"paper: return 3000 against SAC's 2000 at 1M (text)"}}},
       {{"AF-Guide", "SAC", Relation::kAhead, Quantity::kFinal}}},
      {"hopper, maze2d-medium, maze2d-large: similar at 500k, AF-Guide faster (AUC)",
       "In the tasks of Hopper, Maze2d-Medium, and Maze2d-Large, while both AF-Guide and SAC "
       "reach similar performance at 500k steps, AF-Guide converges faster",
       {{"hopper-*", {kFigure3}}, {"maze2d-medium", {kFigure3}}, {"maze2d-large", {kFigure3}}},
       {{"AF-Guide", "SAC", Relation::kSimilar, Quantity::kFinal},
        {"AF-Guide", "SAC", Relation::kAhead, Quantity::kAuc}}},
      {"locomotion and maze2d: AF-Guide learns faster than SAC (AUC)",
       "AF-Guide outperforms SAC in all evaluated locomotion and ball maze environments in "
       "terms of learning speed",
       {{"halfcheetah-*", {kFigure3}},
        {"hopper-*", {kFigure3}},
        {"walker2d-*", {kFigure3}},
        {"maze2d-medium", {kFigure3}},
        {"maze2d-large", {kFigure3}}},
       {{"AF-Guide", "SAC", Relation::kAhead, Quantity::kAuc}}},
      {"locomotion: the dataset makes no large difference to AF-Guide",
       "Different offline datasets do not result in significant performance differences "
       "(locomotion: AF-Guide's final figure on each dataset of one env)",
       {{"halfcheetah-*", {kFigure3}}, {"hopper-*", {kFigure3}}, {"walker2d-*", {kFigure3}}},
       {{"AF-Guide", "AF-Guide", Relation::kSimilar, Quantity::kFinal}},
       /*across_datasets=*/true},
      {"AF-Guide[SAC] like SAC on maze2d-medium",
       "AF-Guide[SAC] (r_g added to the env reward) has a similar performance as SAC in "
       "Maze2d-Medium",
       {{"maze2d-medium", {kFigure4}}},
       {{"AF-Guide[SAC]", "SAC", Relation::kSimilar, Quantity::kFinal}}},
      {"AF-Guide[SAC] fails on halfcheetah-medium and walker2d-medium",
       "AF-Guide[SAC] does not work at all in Halfcheetah and Walker2d (medium data): the guiding "
       "reward does not help or even hinders the training of SAC",
       {{"halfcheetah-medium", {kFigure4}}, {"walker2d-medium", {kFigure4}}},
       {{"SAC", "AF-Guide[SAC]", Relation::kAhead, Quantity::kFinal},
        {"AF-Guide", "AF-Guide[SAC]", Relation::kAhead, Quantity::kFinal}}},
      {"AF-Guide[Imi] below AF-Guide on walker2d-medium-replay and maze2d-large",
       "AF-Guide[Imi] performs worse than AF-Guide in Walker2d (medium-replay data) and "
       "Maze2d-Large",
       {{"walker2d-medium-replay", {kFigure5}}, {"maze2d-large", {kFigure5}}},
       {{"AF-Guide", "AF-Guide[Imi]", Relation::kAhead, Quantity::kFinal}}},
      {"AF-Guide[Imi] close to AF-Guide on halfcheetah-medium-replay",
       "AF-Guide[Imi] is close to AF-Guide in Halfcheetah (medium-replay data)",
       {{"halfcheetah-medium-replay", {kFigure5}}},
       {{"AF-Guide[Imi]", "AF-Guide", Relation::kSimilar, Quantity::kFinal}}},
      {"AF-Guide[Imi] ahead of SAC on halfcheetah-medium-replay and walker2d-medium-replay",
       "AF-Guide[Imi] performs better than SAC in Halfcheetah and slightly better in Walker2d "
       "(medium-replay data)",
       {{"halfcheetah-medium-replay", {kFigure5}}, {"walker2d-medium-replay", {kFigure5}}},
       {{"AF-Guide[Imi]", "SAC", Relation::kAhead, Quantity::kFinal}}},
      {"antmaze-umaze and -diverse: SAC never reaches the goal, AF-Guide does (80%, 60%)",
       "In Antmaze-Umaze, SAC is unable to complete it in 1M steps, whereas AF-Guide has an 80% "
       "success rate when pretrained in the dataset Antmaze-Umaze and a 60% success rate in "
       "Antmaze-Umaze-Diverse",
       {{"antmaze-umaze",
         {"paper: SAC unable to complete it in 1M steps (text)",
          "paper: AF-Guide 80% success at 1M (text)"}},
        {"antmaze-umaze-diverse",
         {"paper: SAC unable to complete it in 1M steps (text)",
          "paper: AF-Guide 60% success at 1M (text)"}}},
       {{"SAC", "", Relation::kNeverSucceeds, Quantity::kSuccess},
        {"AF-Guide", "SAC", Relation::kAhead, Quantity::kSuccess}}},
      {"AF-Guide[TT] below AF-Guide on halfcheetah-medium",
       "AF-Guide[TT] performs worse than AF-Guide in Halfcheetah (medium data)",
       {{"halfcheetah-medium", {kFigure6}}},
       {{"AF-Guide", "AF-Guide[TT]", Relation::kAhead, Quantity::kFinal}}},
      {"AF-Guide[TT] ahead of AF-Guide on hopper-medium and walker2d-medium",
       "AF-Guide[TT] has a clear advantage over AF-Guide in Hopper and Walker2d (medium data)",
       {{"hopper-medium", {kFigure6}}, {"walker2d-medium", {kFigure6}}},
       {{"AF-Guide[TT]", "AF-Guide", Relation::kAhead, Quantity::kFinal}}},
  };
  return claims;
}

// The ClaimTask of `c` covering `task`, or nullptr.
const ClaimTask* Covering(const Claim& c, const std::string& task) {
  for (const ClaimTask& t : c.tasks) {
    const std::string pattern = t.task;
    if (pattern.back() == '*' ? task.rfind(pattern.substr(0, pattern.size() - 1), 0) == 0
                              : task == pattern)
      return &t;
  }
  return nullptr;
}

// A seed whose run stopped before the budget: the furthest env step of its rows.
struct ShortSeed {
  int seed = 0;
  int64_t reached = 0;
};

// Everything a claim reads of one task: its budget and, per method, the summaries of the seeds
// that ran to the budget (their evaluations up to it) and the seeds that stopped short of it.
struct TaskFigures {
  std::string env, family;  // "" when the task registry does not know the task
  int64_t budget = kBudget;
  std::vector<MethodSummary> ret, score, success;             // score: empty when the task has none
  std::map<std::string, std::vector<ShortSeed>> short_seeds;  // by method, in seed order
};

TaskFigures FiguresOf(const ReportData& d, const std::string& task, int last_k) {
  TaskFigures f;
  bool known = false;
  const std::vector<const RunInfo*> runs = RunsOf(d, task);
  const TaskSpec spec = SpecOf(task, runs.empty() ? "" : runs.front()->env, &known);
  if (known) {
    f.env = spec.env;
    f.family = spec.family;
  }
  if (f.env == "walker2d" || f.family == "antmaze") f.budget = kLongBudget;
  // How far each seed ran: the furthest env step of any of its rows.
  const std::vector<MetricRow> all = RowsOf(d, task);
  std::map<std::pair<std::string, int>, int64_t> reached;  // (method, seed)
  for (const MetricRow& r : all) {
    int64_t& step = reached[{r.method, r.seed}];
    step = std::max(step, r.env_step);
  }
  for (const auto& [run, step] : reached)
    if (step < f.budget) f.short_seeds[run.first].push_back({run.second, step});
  // The seeds that ran to the budget, up to the budget.
  std::vector<MetricRow> rows;
  for (const MetricRow& r : all)
    if (r.env_step <= f.budget && reached.at({r.method, r.seed}) >= f.budget) rows.push_back(r);
  f.ret = Summaries(rows, kReportEvalReturn, last_k, 0);
  f.score = Summaries(rows, kReportEvalScore, last_k, 0);
  f.success = Summaries(rows, kReportEvalSuccess, last_k, 0);
  return f;
}

// One side of a test: a method on a task, at that task's budget.
struct Side {
  std::string task, method, shared_from;
  const TaskFigures* figures = nullptr;
  const MethodSummary* ret = nullptr;  // nullptr: no seed ran to the budget
  const MethodSummary* score = nullptr;
  const MethodSummary* success = nullptr;
  std::vector<ShortSeed> short_seeds;  // left out: stopped before the budget

  bool HasRuns() const { return ret != nullptr || !short_seeds.empty(); }
  // The summary a verdict reads: success rate, else the score where the task has one, else the
  // return.
  const MethodSummary* Judged(Quantity q) const {
    if (q == Quantity::kSuccess) return success;
    return figures->score.empty() ? ret : score;
  }
  // The furthest env step of the side's seeds: the budget when one ran to it.
  int64_t Reached() const {
    int64_t step = ret != nullptr ? figures->budget : 0;
    for (const ShortSeed& s : short_seeds) step = std::max(step, s.reached);
    return step;
  }
};

Side SideOf(const ReportData& d, const TaskFigures& f, const std::string& task,
            const std::string& method) {
  const auto short_seeds = f.short_seeds.find(method);
  return {task,
          method,
          SharedFrom(d, task, method),
          &f,
          FindSummary(f.ret, method),
          FindSummary(f.score, method),
          FindSummary(f.success, method),
          short_seeds == f.short_seeds.end() ? std::vector<ShortSeed>{} : short_seeds->second};
}

const SeedStat& StatOf(const MethodSummary& m, Quantity q) {
  return q == Quantity::kAuc ? m.auc : m.final_value;
}

// The values a quantity can take: the interval printed for it is clipped to them (a t interval
// of success rates near 1 can reach past 1; the verdicts read the interval as computed, and
// clipping never moves a bound across 0).
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
};
constexpr Range kSuccessRange{0.0, 1.0};             // a success rate
constexpr Range kSuccessDifferenceRange{-1.0, 1.0};  // one success rate less another

// A difference "+16.6 [+12.4, +20.8]" ("+16.6 (no interval)" with one seed on a side), or with
// `sign` false a mean "6100.0 [5851.6, 6348.4]" ("6100.0" for one seed); the bounds clipped to
// `range`.
std::string Interval(const DifferenceInterval& i, int digits, bool sign = true,
                     Range range = Range{}) {
  auto number = [&](double x) {
    if (std::abs(x) < 0.5 * std::pow(10.0, -digits)) x = 0;  // no "-0.0"
    return sign ? fmt::format("{:+.{}f}", x, digits) : fmt::format("{:.{}f}", x, digits);
  };
  if (std::isnan(i.lo)) return number(i.diff) + (sign ? " (no interval)" : "");
  return fmt::format("{} [{}, {}]", number(i.diff), number(std::clamp(i.lo, range.lo, range.hi)),
                     number(std::clamp(i.hi, range.lo, range.hi)));
}

// The mean over seeds and its 95% t interval: "6100.0 [5851.6, 6348.4]".
std::string MeanCi(const SeedStat& s, int digits, Range range = Range{}) {
  return Interval(MeanInterval(s.per_seed), digits, /*sign=*/false, range);
}

std::string SeedCount(size_t n) { return fmt::format("{} seed{}", n, n == 1 ? "" : "s"); }

// "AF-Guide: return 5980.1 [5780.4, 6179.8] · score 51.2 [49.6, 52.8] (4 seeds)", with what the
// seeds are when they are not the task's own and which were left out short of the budget.
std::string SideCell(const Side& s, Quantity q) {
  const int64_t budget = s.figures->budget;
  if (s.ret == nullptr)
    return fmt::format("{}: no seed at {} yet ({}, the furthest at {})", s.method, Steps(budget),
                       SeedCount(s.short_seeds.size()), Steps(s.Reached()));
  std::vector<std::string> parts;
  if (q == Quantity::kSuccess && s.success != nullptr) {
    // the success rate alone: on the goal tasks the return and the score restate it
    parts.push_back("success " + MeanCi(s.success->final_value, 2, kSuccessRange));
  } else {
    const char* of = q == Quantity::kAuc ? "AUC of " : "";
    parts.push_back(fmt::format("{}return {}", of, MeanCi(StatOf(*s.ret, q), 1)));
    if (s.score != nullptr)
      parts.push_back(fmt::format("{}score {}", of, MeanCi(StatOf(*s.score, q), 1)));
  }
  std::string text;
  for (const std::string& p : parts) text += (text.empty() ? "" : " · ") + p;
  std::string seeds = SeedCount(s.ret->seeds.size());
  if (!s.shared_from.empty()) seeds += fmt::format("; shared: the runs of {}", s.shared_from);
  if (!s.short_seeds.empty()) {
    seeds += "; left out, short of the budget:";
    for (const ShortSeed& x : s.short_seeds)
      seeds += fmt::format("{} seed {} at {}", &x == &s.short_seeds[0] ? "" : ",", x.seed,
                           Steps(x.reached));
  }
  return fmt::format("{}: {} ({})", s.method, text, seeds);
}

enum class Outcome { kSupported, kContradicted, kUnresolved, kShort };
struct Verdict {
  Outcome outcome = Outcome::kUnresolved;
  std::string text;
};

// The margin of "similar" on `f`'s judged metric, against a second side of mean `second_mean`.
double SimilarMargin(const TaskFigures& f, double second_mean) {
  return f.score.empty() ? kSimilarFraction * std::abs(second_mean) : kSimilarPoints;
}

// The verdict of `a` against `b` by the Welch interval of their difference: for kAhead whether
// it excludes 0, for kSimilar whether it lies inside or wholly outside ±margin.
Verdict Judge(Relation relation, const SeedStat& a, const SeedStat& b, const std::string& first,
              double margin, int digits) {
  const size_t na = a.per_seed.size(), nb = b.per_seed.size();
  const std::string at_n = fmt::format("at {} + {} seeds", na, nb);
  if (na < 2 || nb < 2)
    return {Outcome::kUnresolved,
            fmt::format("*not resolved {}* (needs 2 or more seeds of each)", at_n)};
  const DifferenceInterval diff = WelchDifference(a.per_seed, b.per_seed);
  if (relation == Relation::kAhead) {
    if (diff.lo > 0) return {Outcome::kSupported, "**supported**"};
    if (diff.hi < 0) return {Outcome::kContradicted, "**contradicted**"};
    return {Outcome::kUnresolved,
            diff.diff == 0
                ? fmt::format("*not resolved {}* (no difference)", at_n)
                : fmt::format("*not resolved {}* (mean difference {})", at_n,
                              diff.diff > 0 ? "in the claimed direction" : "against the claim")};
  }
  const std::string within = fmt::format("±{:.{}f}", margin, digits);
  if (diff.lo >= -margin && diff.hi <= margin)
    return {Outcome::kSupported, fmt::format("**supported** (interval inside {})", within)};
  if (diff.lo > margin || diff.hi < -margin)
    return {Outcome::kContradicted, fmt::format("**contradicted** ({} {} by more than {})", first,
                                                diff.diff > 0 ? "better" : "worse", within)};
  return {Outcome::kUnresolved,
          fmt::format("*not resolved {}* (interval leaves {})", at_n, within)};
}

// "never reaches the goal": supported when no seed's success rate was above 0 at any evaluation
// up to the budget, contradicted when the t interval of the final success rate lies above 0.
Verdict JudgeNever(const MethodSummary& success) {
  const size_t n = success.seeds.size();
  size_t reached = 0;
  for (double best : success.best.per_seed) reached += best > 0;
  const std::string seen =
      fmt::format("{} of {} reached the goal at some evaluation", reached, SeedCount(n));
  if (n < 2)
    return {Outcome::kUnresolved,
            fmt::format("*not resolved at {}* (needs 2 or more; {})", SeedCount(n), seen)};
  if (reached == 0) return {Outcome::kSupported, fmt::format("**supported** ({})", seen)};
  if (MeanInterval(success.final_value.per_seed).lo > 0)
    return {Outcome::kContradicted, fmt::format("**contradicted** ({})", seen)};
  return {Outcome::kUnresolved, fmt::format("*not resolved at {}* ({})", SeedCount(n), seen)};
}

std::string TestName(const Test& t, const TaskFigures& f, const std::string& task,
                     const std::string& reference) {
  const std::string at = t.quantity == Quantity::kAuc ? fmt::format("AUC to {}", Steps(f.budget))
                         : t.quantity == Quantity::kSuccess
                             ? fmt::format("success at {}", Steps(f.budget))
                             : fmt::format("final at {}", Steps(f.budget));
  if (t.relation == Relation::kNeverSucceeds)
    return fmt::format("{}: {} never reaches the goal", at, t.first);
  const std::string first = reference.empty() ? t.first : fmt::format("{} on {}", t.first, task);
  const std::string second =
      reference.empty() ? t.second : fmt::format("{} on {}", t.second, reference);
  if (t.relation == Relation::kAhead) return fmt::format("{}: {} ahead of {}", at, first, second);
  const std::string margin = f.score.empty() ? fmt::format("±{:.0f}%", 100 * kSimilarFraction)
                                             : fmt::format("±{:.0f} points", kSimilarPoints);
  return fmt::format("{}: {} within {} of {}", at, first, margin, second);
}

// The first task in name order on `env` with runs of `method` of its own; "" when none.
std::string ReferenceDataset(const ReportData& d, const std::map<std::string, TaskFigures>& all,
                             const std::string& env, const std::string& method) {
  for (const auto& [task, f] : all)
    if (!env.empty() && f.env == env &&
        (FindSummary(f.ret, method) != nullptr || f.short_seeds.count(method) > 0) &&
        SharedFrom(d, task, method).empty())
      return task;
  return "";
}

// One row of a claim's table and its outcome.
struct TestRow {
  std::string text;
  Outcome outcome = Outcome::kUnresolved;
  std::string label;    // the task column: "<task>", or "<task> vs <reference>"
  std::string test;     // the test's name, as in the row
  std::string verdict;  // the verdict, as in the row
};

// The row testing `t` on `task`, its second side on `reference` when that is not empty (the
// across-datasets claim); nothing when a side has no runs, or ran to the budget without logging
// the quantity the test reads.
std::optional<TestRow> RowOf(const ReportData& d, const std::map<std::string, TaskFigures>& all,
                             const std::string& task, const std::string& reference, const Test& t,
                             const char* paper) {
  const TaskFigures& f = all.at(task);
  const bool never = t.relation == Relation::kNeverSucceeds;
  const Side a = SideOf(d, f, task, t.first);
  const Side b = never ? Side{}
                       : SideOf(d, all.at(reference.empty() ? task : reference),
                                reference.empty() ? task : reference, t.second);
  if (!a.HasRuns() || (!never && !b.HasRuns())) return std::nullopt;
  const int digits = t.quantity == Quantity::kSuccess ? 2 : 1;
  // The verdict and the difference: on the judged metric (and on the return beside a score),
  // once every side has seeds at the budget.
  Verdict verdict;
  std::string difference = "—";
  if (a.ret == nullptr || (!never && b.ret == nullptr)) {
    const int64_t reached = never ? a.Reached() : std::min(a.Reached(), b.Reached());
    verdict = {Outcome::kShort,
               fmt::format("*runs at {} of {} steps*", Steps(reached), Steps(f.budget))};
  } else if (never) {
    const MethodSummary* ja = a.Judged(t.quantity);
    if (ja == nullptr) return std::nullopt;
    verdict = JudgeNever(*ja);
    difference = fmt::format("no second side; {}'s mean success {}", a.method,
                             MeanCi(ja->final_value, 2, kSuccessRange));
  } else {
    const MethodSummary* ja = a.Judged(t.quantity);
    const MethodSummary* jb = b.Judged(t.quantity);
    if (ja == nullptr || jb == nullptr) return std::nullopt;
    const SeedStat& sa = StatOf(*ja, t.quantity);
    const SeedStat& sb = StatOf(*jb, t.quantity);
    const std::string first =
        reference.empty() ? a.method : fmt::format("{} on {}", a.method, task);
    verdict = Judge(t.relation, sa, sb, first, SimilarMargin(f, sb.mean), digits);
    const char* unit = t.quantity == Quantity::kSuccess ? "success"
                       : f.score.empty()                ? "return"
                                                        : "score";
    const bool success = t.quantity == Quantity::kSuccess;
    difference = fmt::format("{} {}", unit,
                             Interval(WelchDifference(sa.per_seed, sb.per_seed), digits,
                                      /*sign=*/true, success ? kSuccessDifferenceRange : Range{}));
    if (t.quantity != Quantity::kSuccess && !f.score.empty())
      difference += " · return " + Interval(WelchDifference(StatOf(*a.ret, t.quantity).per_seed,
                                                            StatOf(*b.ret, t.quantity).per_seed),
                                            1);
  }
  std::vector<const RunInfo*> runs = RunsOf(d, task);
  if (!reference.empty())
    for (const RunInfo* r : RunsOf(d, reference)) runs.push_back(r);
  const std::string label = reference.empty() ? task : fmt::format("{} vs {}", task, reference);
  return TestRow{fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", label,
                             TestName(t, f, task, reference), SideCell(a, t.quantity),
                             never ? "—" : SideCell(b, t.quantity), difference, verdict.text, paper,
                             ShortProtocol(runs)),
                 verdict.outcome, label, TestName(t, f, task, reference), verdict.text};
}

bool Matches(const ClaimReason& r, int claim, const std::string& task, const TestRow& row) {
  return r.claim == claim && r.task == task &&
         (r.test.empty() || row.test.find(r.test) != std::string::npos);
}

// The reasons under claim `claim`'s table: each row a reason matches, with its reasons (marked
// as measured or as a guess), and each contradicted row none matches; `used` marks the reasons
// that matched.
std::string ReasonsOf(const ReportOptions& o, int claim,
                      const std::vector<std::pair<std::string, TestRow>>& rows,
                      std::vector<bool>* used) {
  std::string out;
  for (const auto& [task, row] : rows) {
    std::string found;
    for (size_t i = 0; i < o.reasons.size(); ++i) {
      const ClaimReason& r = o.reasons[i];
      if (!Matches(r, claim, task, row)) continue;
      (*used)[i] = true;
      found += fmt::format(" {} {}", r.measured ? "**Measured:**" : "**A guess, not tested:**",
                           r.reason);
    }
    if (found.empty() && row.outcome != Outcome::kContradicted) continue;
    out += fmt::format("- {}, {} — {}.{}\n", task, row.test, row.verdict,
                       found.empty() ? " *No reason recorded.*" : found);
  }
  if (out.empty()) return "";
  return fmt::format("Why these rows differ from the paper, as this study found it ({}):\n\n",
                     fs::path(o.reasons_file).filename().string()) +
         out + "\n";
}

}  // namespace

std::vector<ClaimReason> ReadClaimReasons(const std::string& path) {
  if (!fs::exists(path)) Fail("no such reasons file ({})", path);
  const nlohmann::json j = nlohmann::json::parse(ReadFile(path), nullptr, false);
  if (j.is_discarded() || !j.is_array())
    Fail("not a reasons file: not a JSON array of reasons ({})", path);
  std::vector<ClaimReason> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const nlohmann::json& e = j[i];
    const std::string at = fmt::format("reason {}", i + 1);
    if (!e.is_object()) Fail("{} is not a JSON object ({})", at, path);
    for (const auto& [key, value] : e.items())
      if (key != "claim" && key != "task" && key != "test" && key != "kind" && key != "reason")
        Fail("{} has the key '{}'; the keys are claim, task, test, kind, reason ({})", at, key,
             path);
    auto text = [&](const char* key, bool required) {
      if (!e.contains(key)) {
        if (required) Fail("{} has no '{}' ({})", at, key, path);
        return std::string();
      }
      if (!e[key].is_string() || e[key].get<std::string>().empty())
        Fail("{}: '{}' is not a non-empty string ({})", at, key, path);
      return e[key].get<std::string>();
    };
    ClaimReason r;
    if (!e.contains("claim") || !e["claim"].is_number_integer() || e["claim"].get<int>() < 1)
      Fail("{}: 'claim' is not a claim number of claims.md, 1 or more ({})", at, path);
    r.claim = e["claim"].get<int>();
    r.task = text("task", true);
    r.test = text("test", false);
    const std::string kind = text("kind", true);
    if (kind != "measured" && kind != "guess")
      Fail("{}: kind '{}' is neither 'measured' nor 'guess' ({})", at, kind, path);
    r.measured = kind == "measured";
    r.reason = text("reason", true);
    if (r.reason.find('\n') != std::string::npos)
      Fail("{}: the reason holds a line break ({})", at, path);
    out.push_back(std::move(r));
  }
  return out;
}

std::string ClaimsMarkdown(const ReportData& d, const ReportOptions& o) {
  std::string md = Header(o, "the paper's claims against these runs", AllRuns(d));
  md += fmt::format(
      "- each row tests one thing a claim says on one task, at the paper's budget for that task: "
      "{} env steps, {} for walker2d and antmaze; a run's final figure is the mean of its last {} "
      "evaluations at or before the budget, its AUC the time average of its curve from the "
      "first evaluation to the last at or before the budget, its success the final figure of "
      "its success rate; a seed whose run stopped before the budget is left out (the cell "
      "names it), and a side with no seed at the budget gets no verdict: the row says how far "
      "its runs are (*runs at 100k of 500k steps*)\n"
      "- each side gives the mean over seeds with its 95% Student t interval (n − 1 degrees of "
      "freedom) of the return and, where the task is scored, the D4RL normalized score (×100), or "
      "on success rows the success rate alone; the difference is first − second with a 95% "
      "Welch t interval (unequal variances, "
      "Welch-Satterthwaite degrees of freedom), which stays honest at the 3 to 5 seeds a study "
      "has; the verdict reads the normalized score where the task has one, else the return "
      "(the success rate for success rows); a success interval is printed clipped to the values "
      "a success rate can take ([0, 1], a difference [−1, 1]), which never changes a verdict\n"
      "- verdict for \"ahead\": **supported** when the interval of the difference lies above 0, "
      "**contradicted** when below, otherwise *not resolved at n + m seeds* with the sign of "
      "the mean difference; an interval that contains 0 never supports a difference\n"
      "- every verdict needs 2 or more seeds at the budget on each side; with fewer the row is "
      "*not resolved*\n"
      "- verdict for \"within\" (the paper's \"similar\", \"close\", \"no significant "
      "difference\"): an equivalence test with a margin of ±{:.0f} points of the normalized "
      "score (a tenth of the way from the random policy to the expert; ±{:.0f}% of the second "
      "side's mean return on a task without a score): **supported** when the whole interval of "
      "the difference lies inside the margin, **contradicted** when it lies wholly outside it, "
      "otherwise *not resolved at n + m seeds*\n"
      "- verdict for \"never reaches the goal\": **supported** when no seed's success rate was "
      "above 0 at any evaluation up to the budget, **contradicted** when the 95% t interval of "
      "its final success rate lies above 0, otherwise *not resolved at n seeds*\n"
      "- \"paper:\" is the paper's own figure as its text states it; where the paper shows it "
      "only in a plot, the row names the figure (\"read off the plot\") and quotes no number\n"
      "- {} does not read the dataset: a task without {} runs of its own shows those of another "
      "dataset of its env (\"shared\"), so rows of one env that share them are not independent\n"
      "- the runs use afbench's own datasets and budgets (see each row's protocol), not the "
      "paper's unless stated\n\n",
      Steps(kBudget), Steps(kLongBudget), o.last_k, kSimilarPoints, 100 * kSimilarFraction,
      kSharedMethod, kSharedMethod);
  std::map<std::string, TaskFigures> figures;  // every task, name order
  for (const std::string& task : Tasks(d)) figures.emplace(task, FiguresOf(d, task, o.last_k));

  std::string overview =
      "| claim | rows | supported | contradicted | not resolved | short of the budget |\n"
      "|---|---|---|---|---|---|\n";
  std::string body;
  std::vector<bool> used(o.reasons.size(), false);
  // each distinct test once: claims 3 and 4 share the AUC rows of the tasks claim 3 covers
  std::map<std::pair<std::string, std::string>, Outcome> distinct;
  int index = 0;
  for (const Claim& c : PaperClaims()) {
    ++index;
    std::string rows;
    std::vector<std::pair<std::string, TestRow>> tested;  // (task, row) for the reasons
    std::map<Outcome, int> count;
    for (const auto& [task, f] : figures) {
      const ClaimTask* covered = Covering(c, task);
      if (covered == nullptr) continue;
      for (size_t k = 0; k < c.tests.size(); ++k) {
        const Test& t = c.tests[k];
        std::string reference;  // across datasets: the second side's task
        if (c.across_datasets) {
          if (f.family != "locomotion") continue;
          reference = ReferenceDataset(d, figures, f.env, t.second);
          if (reference.empty() || reference == task) continue;
        }
        const char* paper = covered->paper.size() == 1 ? covered->paper[0] : covered->paper[k];
        const std::optional<TestRow> row = RowOf(d, figures, task, reference, t, paper);
        if (!row) continue;
        rows += row->text;
        ++count[row->outcome];
        tested.emplace_back(task, *row);
        distinct[{row->label, row->test}] = row->outcome;
      }
    }
    if (rows.empty()) {
      overview += fmt::format("| {}. {} | not tested | | | | |\n", index, c.title);
      continue;
    }
    body += fmt::format("## Claim {}: {}\n\n", index, c.quote);
    body +=
        "| task | test | first | second | first − second [95% t interval] | verdict | paper | "
        "protocol |\n|---|---|---|---|---|---|---|---|\n" +
        rows + "\n";
    const int supported = count[Outcome::kSupported], contradicted = count[Outcome::kContradicted],
              unresolved = count[Outcome::kUnresolved], short_rows = count[Outcome::kShort];
    const int total = supported + contradicted + unresolved + short_rows;
    body += fmt::format(
        "{} of {} row(s) support it, {} contradicted, {} not resolved, {} short of the "
        "budget.\n\n",
        supported, total, contradicted, unresolved, short_rows);
    if (!o.reasons_file.empty()) body += ReasonsOf(o, index, tested, &used);
    overview += fmt::format("| {}. {} | {} | {} | {} | {} | {} |\n", index, c.title, total,
                            supported, contradicted, unresolved, short_rows);
  }
  for (size_t i = 0; i < used.size(); ++i)
    if (!used[i]) {
      const ClaimReason& r = o.reasons[i];
      Fail("reason {} (claim {} on {}{}) matches no row of this report ({})", i + 1, r.claim,
           r.task, r.test.empty() ? "" : fmt::format(", test '{}'", r.test), o.reasons_file);
    }
  std::map<Outcome, int> tally;
  for (const auto& [test, outcome] : distinct) ++tally[outcome];
  const std::string tests =
      distinct.empty()
          ? ""
          : fmt::format(
                "Distinct tests (a row two claims share counted once): {}, of which {} supported, "
                "{} contradicted, {} not resolved, {} short of the budget.\n\n",
                distinct.size(), tally[Outcome::kSupported], tally[Outcome::kContradicted],
                tally[Outcome::kUnresolved], tally[Outcome::kShort]);
  return md + "## Overview\n\n" +
         "\"not tested\": no task the claim covers has runs of every method it compares.\n\n" +
         overview + "\n" + tests + body;
}

}  // namespace afb::reports
