#include "datagen/dataset_report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <span>
#include <variant>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/provenance.h"
#include "datagen/behavior_train.h"
#include "datagen/locomotion_recipe.h"
#include "datasets/action_free_view.h"
#include "datasets/cache.h"
#include "datasets/inspect.h"
#include "datasets/tasks.h"

namespace afb::data {
namespace {

namespace fs = std::filesystem;

// D4RL's figures for its dataset of the same name (facts.md §2.3; the accepted score
// ranges for the behavior data). Episode counts are TFDS's for the v0 files.
struct Published {
  const char* n;
  const char* episodes;
  const char* accepted;  // normalized score range accepted for the data
};
const std::map<std::string, Published>& PublishedFigures() {
  static const std::map<std::string, Published> m = {
      {"halfcheetah-medium", {"1,000,000", "1,002 (v0)", "35–50"}},
      {"hopper-medium", {"1,000,000", "3,064 (v0)", "35–65"}},
      {"walker2d-medium", {"1,000,000", "5,315 (v0)", "50–80"}},
      {"halfcheetah-medium-replay", {"202,000 (unconfirmed)", "—", "below medium"}},
      {"hopper-medium-replay", {"402,000 (unconfirmed)", "—", "below medium"}},
      {"walker2d-medium-replay", {"302,000 (unconfirmed)", "—", "below medium"}},
      {"halfcheetah-medium-expert", {"2,000,000", "—", "between medium and expert (≥ 85)"}},
      {"hopper-medium-expert",
       {"1,999,906 (unconfirmed)", "—", "between medium and expert (≥ 85)"}},
      {"walker2d-medium-expert",
       {"1,999,995 (unconfirmed)", "—", "between medium and expert (≥ 85)"}},
      {"maze2d-umaze", {"1,000,000 (unconfirmed)", "—", "—"}},
      {"maze2d-medium", {"2,000,000 (unconfirmed)", "—", "—"}},
      {"maze2d-large", {"4,000,000 (unconfirmed)", "—", "—"}},
      {"antmaze-umaze", {"1,000,000", "10,154 (v0)", "—"}},
      {"antmaze-umaze-diverse", {"1,000,000", "1,154 (v0)", "—"}},
  };
  return m;
}

std::string Thousands(int64_t v) {
  std::string s = std::to_string(v), out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (i && (s.size() - i) % 3 == 0) out += ',';
    out += s[i];
  }
  return out;
}

// The first file of the task in the search folders, or "".
std::string FindFile(const TaskSpec& t) {
  for (const std::string& dir : DatasetSearchDirs()) {
    const fs::path p = fs::path(dir) / t.d4rl_file;
    if (fs::exists(p)) return p.string();
  }
  return "";
}

std::string Meta(const DatasetSummary& s, const std::string& key) {
  for (const auto& [k, v] : s.metadata)
    if (k == key || k == "metadata/" + key) return v;
  return "";
}

// "medium policy at env step 120000, sampled-action evaluation score 41.2" from the policy
// sidecar a locomotion file records (afbench/policy), or "".
std::string PolicyText(const DatasetSummary& s) {
  const std::string text = Meta(s, "afbench/policy");
  if (text.empty()) return "";
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return "";
  std::string out = fmt::format("{} policy at env step {}", j.value("label", "?"),
                                j.value("env_steps", int64_t{-1}));
  if (j.contains("sampled_eval") && j["sampled_eval"].contains("normalized_score"))
    out += fmt::format(", its sampled-action evaluation score {:.1f}",
                       j["sampled_eval"]["normalized_score"].get<double>());
  if (j.contains("training_finished") && !j["training_finished"].get<bool>())
    out += fmt::format(" (training not finished: {} of {} steps)",
                       j.value("evaluated_up_to", int64_t{-1}),
                       j["training"].value("total_steps", int64_t{-1}));
  return out;
}

// "1,000 recipe episodes; the ant reached its own target in 956 (95.6%) and visited the eval
// goal in 955 (reacher: env step 840000, commit 7c2ee0fdec65)" from an antmaze file's metadata,
// or "" (a file without these counts, e.g. D4RL's own, or with unreadable ones).
std::string AntMazeText(const DatasetSummary& s) {
  auto count = [&](const char* key) -> int64_t {
    const std::string v = Meta(s, key);
    try {
      return v.empty() ? -1 : std::stoll(v);
    } catch (const std::exception&) {
      return -1;
    }
  };
  const int64_t n = count("afbench/episodes"), k = count("afbench/reached_target");
  if (n <= 0 || k < 0) return "";
  std::string out =
      fmt::format("{} recipe episodes; the ant reached its own target in {} ({:.1f}%)",
                  Thousands(n), Thousands(k), 100.0 * double(k) / double(n));
  if (const int64_t w = count("afbench/episodes_with_reward"); w >= 0)
    out += fmt::format(" and visited the eval goal in {}", Thousands(w));
  const std::string step = Meta(s, "afbench/policy_env_steps");
  const std::string commit = Meta(s, "afbench/policy_git_commit");
  if (!step.empty())
    out +=
        fmt::format(" (reacher: env step {}{})", step,
                    commit.empty() ? "" : ", commit " + commit.substr(commit.front() == '"', 12));
  return out;
}

// One row per behavior policy found in the behavior folder.
std::string BehaviorSection() {
  const std::string root = DefaultBehaviorDir();
  std::string rows;
  for (const char* env : {"halfcheetah", "hopper", "walker2d"}) {
    for (const char* label : {"medium", "expert"}) {
      const fs::path path = fs::path(root) / env / (std::string(label) + ".json");
      if (!fs::exists(path)) {
        rows += fmt::format("| {} | {} | not trained yet | | | | |\n", env, label);
        continue;
      }
      const nlohmann::json j = nlohmann::json::parse(ReadFile(path.string()), nullptr, false);
      if (j.is_discarded()) Fail("{}: not valid JSON", path.string());
      auto score = [&](const char* key) {
        return j.contains(key) && j[key].contains("normalized_score")
                   ? fmt::format("{:.1f}", j[key]["normalized_score"].get<double>())
                   : std::string("—");
      };
      std::string state = "—";
      if (j.contains("training_finished")) {
        const int64_t upto = j.value("evaluated_up_to", int64_t{-1});
        const bool done = j["training_finished"].get<bool>();
        state = j.contains("select_candidates")
                    ? fmt::format("best of {} re-evaluated snapshots up to step {}{}",
                                  j["select_candidates"].size(), upto, done ? " (finished)" : "")
                : done ? "finished"
                       : fmt::format("best of the evaluations up to step {}", upto);
      }
      rows += fmt::format("| {} | {} | {} | {} | {} | {} | `{}` |\n", env, label,
                          j.value("env_steps", int64_t{-1}), score("deterministic_eval"),
                          score("sampled_eval"), state, j.value("git_commit", "?"));
    }
  }
  std::string md = "\n## Behavior policies (`datasets/behavior/`)\n\n";
  md += fmt::format(
      "SAC with SB3 defaults (one gradient step per env step), 1M env steps planned per env; "
      "scores are D4RL normalized ×100 of the training's evaluations, 10 episodes each "
      "(deterministic tanh(mean) and sampled actions). Medium = the first evaluation whose "
      "sampled-action score reached the threshold (halfcheetah {:.0f}, hopper {:.0f}, walker2d "
      "{:.0f}). Expert = `afbench behavior select`: the snapshots with the best sampled-action "
      "evaluations re-run for more sampled-action episodes (the sidecar says how many), the "
      "best mean kept; its sampled score is of that re-evaluation (an older expert without a "
      "selection is the best 10-episode evaluation so far). Made by "
      "`datasets/behavior/train_all.sh`.\n\n",
      DefaultMediumScore("halfcheetah"), DefaultMediumScore("hopper"),
      DefaultMediumScore("walker2d"));
  md += "| env | policy | env step | deterministic score | sampled score | training | commit |\n";
  md += "|---|---|---:|---:|---:|---|---|\n";
  return md + rows;
}

// medium-expert: one row for each part (generation records the medium rows), so the expert
// level (at least 85) is checked on the data itself.
std::string PartRows(const std::string& path, const TaskSpec& t) {
  ReadOptions ro;
  ro.observations = ro.actions = ro.next_observations = ro.infos = false;
  const OfflineDataset d = ReadDataset(path, ro);
  const auto it = d.metadata.find("afbench/medium_transitions");
  if (it == d.metadata.end() || !std::holds_alternative<int64_t>(it->second)) return "";
  const int64_t keep = std::get<int64_t>(it->second);
  if (keep < 0 || keep > d.size)
    Fail("{}: afbench/medium_transitions {} is not in [0, {}]", path, keep, d.size);
  const double range = t.ref_max - t.ref_min;
  std::string rows;
  for (const bool expert : {false, true}) {
    // D4RL's split rule inside the part (its unfinished tail dropped)
    const int64_t begin = expert ? keep : 0, len = expert ? d.size - keep : keep;
    int64_t kept = 0;
    const std::vector<Trajectory> r = FindTrajectories(
        std::span(d.terminals).subspan(begin, len), std::span(d.timeouts).subspan(begin, len),
        std::span(d.rewards).subspan(begin, len), &kept);
    const double n = static_cast<double>(std::max<size_t>(r.size(), 1));
    double mean = 0, sq = 0;
    for (const Trajectory& x : r) mean += x.episode_return / n;
    for (const Trajectory& x : r) sq += (x.episode_return - mean) * (x.episode_return - mean) / n;
    const double sd = std::sqrt(sq), score = NormalizedScore(t, mean);
    const std::string mark = !expert ? "" : score >= 85.0 ? " (≥ 85)" : " (BELOW 85)";
    rows +=
        fmt::format("| ↳ {} part | {} | {} | {:.1f} ± {:.1f} | {:.1f} ± {:.1f}{} | | | {} | |\n",
                    expert ? "expert" : "medium", Thousands(expert ? d.size - keep : keep),
                    Thousands(static_cast<int64_t>(r.size())), mean, sd, score, 100.0 * sd / range,
                    mark, expert ? "≥ 85" : "as medium");
  }
  return rows;
}

}  // namespace

void WriteDatasetsReport(const DatasetsReportOptions& options) {
  std::vector<const TaskSpec*> tasks;
  if (options.tasks.empty()) {
    for (const TaskSpec& t : AllTasks())
      if (t.family == "locomotion" || t.family == "maze2d" || t.family == "antmaze")
        tasks.push_back(&t);
  } else {
    for (const std::string& name : options.tasks) tasks.push_back(&FindTask(name));
  }
  std::string md;
  md += "# Datasets made by `afbench dataset make`\n\n";
  md += "Generated by `afbench dataset report";
  if (!options.tasks.empty()) md += " --tasks " + fmt::format("{}", fmt::join(options.tasks, " "));
  if (!options.out.empty()) md += " --out " + options.out;
  md +=
      "` from the files in the dataset cache (`$AFBENCH_DATA`, default "
      "`~/.cache/afbench/datasets`). Episodes are split by D4RL's rule (an episode ends at a "
      "terminal or a timeout; an unfinished tail is dropped); returns are undiscounted sums "
      "over those episodes (for maze2d: over the segments between reached navigation "
      "targets); the normalized score is D4RL's ×100 of the mean return (facts.md §2.4). D4RL "
      "columns: its file's N (facts.md §2.3), TFDS's episode count for the v0 file, and the "
      "normalized-score range expected of such data (facts.md). Generation wall times are those "
      "the files recorded when they were made, with the threads used; this report was "
      "written on " +
      MachineDescription() + " by afbench at commit " + SourceCommit() + ".\n\n";
  md +=
      "| dataset | N | episodes | return mean ± std | normalized score | D4RL N | D4RL "
      "episodes | accepted score | generation wall s (threads) |\n";
  md += "|---|---:|---:|---:|---:|---:|---:|---|---:|\n";
  std::string how;
  for (const TaskSpec* t : tasks) {
    const auto pub = PublishedFigures().find(t->name);
    const Published p = pub != PublishedFigures().end() ? pub->second : Published{"—", "—", "—"};
    const std::string path = FindFile(*t);
    if (path.empty()) {
      md += fmt::format("| {} | not generated | | | | {} | {} | {} | |\n", t->name, p.n, p.episodes,
                        p.accepted);
      continue;
    }
    const DatasetSummary s = SummarizeDatasetFile(path);
    // maze2d "episodes" are segments between navigation targets, not evaluation episodes, so
    // D4RL's score (made for 1000-step evaluation episodes) says nothing about them.
    const double range = t->ref_max - t->ref_min;
    std::string score = "—";
    if (range > 0 && s.num_trajectories > 0 && t->family != "maze2d") {
      const double mean = NormalizedScore(*t, s.return_mean);
      score = fmt::format("{:.1f} ± {:.1f}", mean, 100.0 * s.return_std / range);
      // The accepted medium ranges: say whether the data is inside.
      const std::map<std::string, std::pair<double, double>> medium = {
          {"halfcheetah-medium", {35, 50}},
          {"hopper-medium", {35, 65}},
          {"walker2d-medium", {50, 80}}};
      if (const auto m = medium.find(t->name); m != medium.end())
        score +=
            mean >= m->second.first && mean <= m->second.second ? " (in range)" : " (OUT of range)";
    }
    const std::string secs = Meta(s, "afbench/generate_seconds");
    const std::string threads = Meta(s, "afbench/threads");
    md += fmt::format("| {} | {} | {} | {:.1f} ± {:.1f} | {} | {} | {} | {} | {} |\n", t->name,
                      Thousands(s.size), Thousands(s.num_trajectories), s.return_mean, s.return_std,
                      score, p.n, p.episodes, p.accepted,
                      secs.empty() ? "—"
                                   : fmt::format("{:.0f}{}", std::stod(secs),
                                                 threads.empty() ? "" : " (" + threads + ")"));
    if (t->dataset == "medium-expert" && range > 0) md += PartRows(path, *t);
    const std::string policy = PolicyText(s);
    const std::string goals = t->family == "antmaze" ? AntMazeText(s) : "";
    how += fmt::format(
        "- **{}** (`{}`, seed {}): {}{}{}\n", t->name, fs::path(path).filename().string(),
        Meta(s, "afbench/seed"), Meta(s, "afbench/recipe"),
        policy.empty() ? ""
                       : fmt::format(". Sampled from{}: the {}",
                                     t->dataset == "medium-expert" ? " (expert part)" : "", policy),
        goals.empty() ? "" : ". " + goals);
  }
  md += "\n## How each was made\n\n" + (how.empty() ? std::string("(no files yet)\n") : how);
  if (options.tasks.empty()) md += BehaviorSection();
  if (options.out.empty()) {
    fmt::print("{}", md);
  } else {
    WriteFileAtomic(options.out, md);
    fmt::print("wrote {}\n", options.out);
  }
}

}  // namespace afb::data
