#include "suite/sweep/manifest.h"

#include <fmt/format.h>

#include <algorithm>
#include <exception>
#include <filesystem>

#include "algos/online/methods.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "datasets/tasks.h"
#include "suite/sweep/util.h"

namespace afb::sweep {
namespace {

namespace fs = std::filesystem;

// A cell's run folder is a folder inside the sweep folder: sweep.json can be edited by hand, and
// `sweep cell` writes (and `status` reads) whatever folder it names. Checked lexically: relative,
// no `..` component, and still inside once normalised ("a/./b" is fine, "." is the sweep folder).
void CheckCellDir(const std::string& manifest, size_t i, const std::string& dir) {
  const fs::path p(dir);
  bool inside = !dir.empty() && p.is_relative() && !p.has_root_name() && !p.has_root_directory();
  for (const fs::path& part : p) inside = inside && part != "..";
  const fs::path normal = p.lexically_normal();
  inside = inside && !normal.empty() && normal != "." && *normal.begin() != "..";
  if (!inside)
    Fail(
        "{}: cell {} has dir {}, which is not a folder inside the sweep folder (it must be a "
        "relative path without .. components)",
        manifest, i, json(dir).dump());  // (JSON-escaped: one line whatever it holds)
}

}  // namespace

std::string Manifest::ToJson() const {
  json j;
  j["format"] = format;
  j["afbench_version"] = version;
  j["commit"] = commit;
  j["name"] = name;
  j["created"] = created;
  j["command"] = command;
  j["preset"] = preset;
  j["steps"] = steps;
  json tt;
  for (const TtSearchField& f : kTtSearchFields) tt[f.key] = f.get(tt_search);
  j["tt_search"] = tt;
  json settings = json::object();
  for (const auto& [k, v] : set) settings[k] = v;
  j["set"] = settings;
  j["tasks"] = tasks;
  j["methods"] = methods;
  j["seeds"] = seeds;
  j["backend"] = backend;
  j["slurm"] = {{"partition", slurm.partition},
                {"time", slurm.time},
                {"mem", slurm.mem},
                {"cpus_per_task", slurm.cpus_per_task}};
  j["pretrain"] = json::array();
  for (size_t i = 0; i < pretrain.size(); ++i)
    j["pretrain"].push_back(
        {{"index", i}, {"task", pretrain[i].task}, {"planner", pretrain[i].planner}});
  j["cells"] = json::array();
  for (size_t i = 0; i < cells.size(); ++i) {
    const SweepCell& c = cells[i];
    j["cells"].push_back({{"index", i},
                          {"task", c.task},
                          {"method", c.method},
                          {"seed", c.seed},
                          {"total_steps", c.total_steps},
                          {"dir", c.dir},
                          {"pretrain", c.pretrain}});
  }
  return j.dump(2) + "\n";
}

std::string ManifestPath(const std::string& dir) { return dir + "/sweep.json"; }

Manifest LoadManifest(const std::string& dir) {
  const std::string path = ManifestPath(dir);
  if (!fs::exists(path))
    Fail("{} is not a sweep folder (no sweep.json); `afbench sweep --tasks ... --out {}` makes one",
         dir, dir);
  const json j = json::parse(ReadFile(path), nullptr, false);
  if (j.is_discarded() || !j.is_object()) Fail("{} is not readable JSON", path);
  Manifest m;
  const int format = j.value("format", -1);
  const std::string version = j.value("afbench_version", std::string("?"));
  if (format != kManifestFormat || version != AFB_VERSION)
    Fail(
        "{} was written by afbench {} (sweep format {}); this is afbench {} (format {}): "
        "continue it with that version, or start a new sweep with another --out",
        path, version, format, AFB_VERSION, kManifestFormat);
  try {
    m.commit = j.at("commit");
    m.name = j.at("name");
    m.created = j.at("created");
    m.command = j.at("command");
    m.preset = j.at("preset");
    m.steps = j.at("steps");
    // (a manifest from before the field: the preset's search, as its cells were then run)
    m.tt_search = FindPreset(m.preset).tt_search;
    if (j.contains("tt_search"))
      for (const TtSearchField& f : kTtSearchFields)
        f.set(m.tt_search, j.at("tt_search").at(f.key).get<int>());
    if (j.contains("set"))  // (none before the field)
      for (const auto& [k, v] : j.at("set").items()) {
        runner::CheckTrainSetting(k, v.get<std::string>());  // a hand edit is checked too
        m.set.emplace_back(k, v.get<std::string>());
      }
    m.tasks = j.at("tasks").get<std::vector<std::string>>();
    m.methods = j.at("methods").get<std::vector<std::string>>();
    m.seeds = j.at("seeds").get<std::vector<int>>();
    m.backend = j.at("backend");
    const json& s = j.at("slurm");
    m.slurm = {s.at("partition"), s.at("time"), s.at("mem"), s.at("cpus_per_task")};
    for (const json& p : j.at("pretrain")) m.pretrain.push_back({p.at("task"), p.at("planner")});
    for (const json& c : j.at("cells"))
      m.cells.push_back({c.at("task"), c.at("method"), c.at("seed"), c.at("total_steps"),
                         c.at("dir"), c.at("pretrain")});
  } catch (const std::exception& e) {
    Fail("{}: not a sweep manifest ({})", path, e.what());
  }
  for (size_t i = 0; i < m.cells.size(); ++i) {
    CheckCellDir(path, i, m.cells[i].dir);
    const int j = m.cells[i].pretrain;
    if (j < -1 || j >= static_cast<int>(m.pretrain.size()))
      Fail("{}: cell {} names pretraining job {}, which the sweep does not have (0 to {}, or -1)",
           path, i, j, static_cast<int>(m.pretrain.size()) - 1);
  }
  return m;
}

runner::CellSpec Spec(const Manifest& m, const std::string& dir, int i) {
  const SweepCell& c = m.cells.at(i);
  const TaskSpec& task = FindTask(c.task);
  runner::CellSpec spec =
      runner::MakeCell(task, online::FindMethod(c.method), c.seed, FindPreset(m.preset),
                       c.total_steps, dir + "/" + task.name);
  spec.dir = dir + "/" + c.dir;
  spec.tt_search = m.tt_search;
  spec.train_settings = m.set;
  return spec;
}

std::string CellName(const SweepCell& c) {
  return fmt::format("{} {} seed {}", c.task, online::FindMethod(c.method).report_name, c.seed);
}

std::string CellShape(const Manifest& m) {
  auto n = [](size_t k, const char* what) {
    return fmt::format("{} {}{}", k, what, k == 1 ? "" : "s");
  };
  return fmt::format("{} ({} x {} x {})", n(m.cells.size(), "cell"), n(m.tasks.size(), "task"),
                     n(m.methods.size(), "method"), n(m.seeds.size(), "seed"));
}

std::string CellsDiffer(const Manifest& have, const Manifest& want) {
  if (have.preset != want.preset)
    return fmt::format("preset {} there, {} asked for", have.preset, want.preset);
  const bool tt = std::any_of(want.cells.begin(), want.cells.end(), [](const SweepCell& c) {
    return online::FindMethod(c.method).planner == online::PlannerKind::kTrajectory;
  });
  if (tt && have.tt_search != want.tt_search)
    return fmt::format("AF-Guide[TT] search {} there, {} asked for", have.tt_search.Describe(),
                       want.tt_search.Describe());
  auto settings = [](const Manifest& m) {
    std::string t;
    for (const auto& [k, v] : m.set) t += fmt::format("{}{}={}", t.empty() ? "" : " ", k, v);
    return t.empty() ? std::string("none") : t;
  };
  if (settings(have) != settings(want))
    return fmt::format("train settings {} there, {} asked for", settings(have), settings(want));
  auto describe = [](const SweepCell& c) {
    return fmt::format("{} ({} steps)", c.dir, c.total_steps);
  };
  for (size_t i = 0; i < std::max(have.cells.size(), want.cells.size()); ++i) {
    const std::string a = i < have.cells.size() ? describe(have.cells[i]) : "none";
    const std::string b = i < want.cells.size() ? describe(want.cells[i]) : "none";
    if (a != b)
      return fmt::format("{} cells there, {} asked for; cell {} is {} there, {} here",
                         have.cells.size(), want.cells.size(), i, a, b);
  }
  return "";
}

}  // namespace afb::sweep
