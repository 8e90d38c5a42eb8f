#include "datasets/offline_dataset.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <optional>

#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "datasets/hdf5_file.h"

namespace afb::data {
namespace {

// How a known key is stored and where it lands in OfflineDataset.
enum class Shape { kVector, kMatrix };  // (N,) [or (N, 1)] vs (N, D)
enum class Element { kFloat, kBool };

struct KeySpec {
  const char* key;
  Shape shape;
  Element element;
  bool required;
};

constexpr KeySpec kKeys[] = {
    {"observations", Shape::kMatrix, Element::kFloat, true},
    {"actions", Shape::kMatrix, Element::kFloat, true},
    {"rewards", Shape::kVector, Element::kFloat, true},
    {"terminals", Shape::kVector, Element::kBool, true},
    {"timeouts", Shape::kVector, Element::kBool, false},
    {"next_observations", Shape::kMatrix, Element::kFloat, false},
    {"infos/qpos", Shape::kMatrix, Element::kFloat, false},
    {"infos/qvel", Shape::kMatrix, Element::kFloat, false},
    {"infos/goal", Shape::kMatrix, Element::kFloat, false},
};

// Where a key's values go in OfflineDataset, and which dim its column count sets.
struct Target {
  std::vector<float>* floats = nullptr;
  std::vector<uint8_t>* bools = nullptr;
  int* dim = nullptr;
};

Target TargetFor(const std::string& key, OfflineDataset* d) {
  if (key == "observations") return {&d->observations, nullptr, nullptr};
  if (key == "actions") return {&d->actions, nullptr, nullptr};
  if (key == "rewards") return {&d->rewards, nullptr, nullptr};
  if (key == "next_observations") return {&d->next_observations, nullptr, nullptr};
  if (key == "infos/qpos") return {&d->qpos, nullptr, &d->nq};
  if (key == "infos/qvel") return {&d->qvel, nullptr, &d->nv};
  if (key == "infos/goal") return {&d->goals, nullptr, &d->goal_dim};
  if (key == "terminals") return {nullptr, &d->terminals, nullptr};
  if (key == "timeouts") return {nullptr, &d->timeouts, nullptr};
  Fail("no target for key '{}'", key);
}

bool Wanted(const std::string& key, const ReadOptions& o) {
  if (key == "observations") return o.observations;
  if (key == "actions") return o.actions;
  if (key == "next_observations") return o.next_observations;
  if (key.rfind("infos/", 0) == 0) return o.infos;
  return true;  // rewards, terminals, timeouts
}

std::string ShapeString(const std::vector<int64_t>& shape) {
  if (shape.size() == 1) return fmt::format("({},)", shape[0]);
  return fmt::format("({})", fmt::join(shape, ", "));
}

// First non-finite entry of a (cols x rows) column-major array, as a problem text.
std::optional<std::string> FindNonFinite(const std::string& key, const std::vector<float>& v,
                                         int cols) {
  int64_t count = 0;
  int64_t first = -1;
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      if (first < 0) first = static_cast<int64_t>(i);
      ++count;
    }
  }
  if (count == 0) return std::nullopt;
  const float bad = v[first];
  const std::string kind = std::isnan(bad) ? "NaN" : "inf";
  if (cols <= 1)
    return fmt::format("'{}' has {} non-finite values (first: {} at row {})", key, count, kind,
                       first);
  return fmt::format("'{}' has {} non-finite values (first: {} at row {}, column {})", key, count,
                     kind, first / cols, first % cols);
}

void AppendHashPart(std::string* buf, const std::string& key, const void* data, size_t bytes,
                    int64_t rows, int64_t cols) {
  if (bytes == 0) return;
  buf->append(key);
  buf->push_back('\0');
  const uint64_t part[3] = {static_cast<uint64_t>(rows), static_cast<uint64_t>(cols),
                            Checksum64(data, bytes)};
  buf->append(reinterpret_cast<const char*>(part), sizeof(part));
}

// Reads metadata/* into a map; unsupported entries (string arrays, compound types) are skipped.
void ReadMetadata(const Hdf5File& file, Metadata* out, std::vector<std::string>* problems) {
  for (const std::string& rel : file.ListDatasets("metadata")) {
    const std::string key = rel;  // ListDatasets returns "metadata/..." paths
    const std::string name = key.substr(std::string("metadata/").size());
    try {
      const H5DatasetInfo info = file.Describe(key);
      const bool single = info.num_elements() == 1;
      if (info.kind == H5Kind::kString && single) {
        (*out)[name] = file.ReadString(key);
      } else if (info.kind == H5Kind::kInteger && single) {
        (*out)[name] = file.ReadInt(key);
      } else if (info.kind == H5Kind::kBool && single) {
        uint8_t b = 0;
        file.ReadBools(key, &b, 1);
        (*out)[name] = static_cast<int64_t>(b);
      } else if (info.kind == H5Kind::kFloat && info.shape.empty()) {
        (*out)[name] = file.ReadDouble(key);
      } else if (info.kind == H5Kind::kFloat) {
        file.CheckSize(info, sizeof(float));  // before allocating for it
        FloatArray a;
        a.shape = info.shape;
        a.values.resize(info.num_elements());
        file.ReadFloats(key, a.values.data(), info.num_elements());
        (*out)[name] = std::move(a);
      }
    } catch (const Error& e) {
      problems->push_back(e.what());
    }
  }
}

}  // namespace

// --- OfflineDataset ---

void OfflineDataset::CheckConsistent() const {
  const auto check = [&](const char* key, size_t actual, int64_t cols, bool required) {
    if (actual == 0 && !required) return;
    const int64_t want = size * cols;
    if (static_cast<int64_t>(actual) != want)
      Fail("dataset '{}' has {} values, expected {} ({} x {})", key, actual, want, cols, size);
  };
  AFB_CHECK_GE(size, 0);
  check("observations", observations.size(), obs_dim, false);
  check("actions", actions.size(), act_dim, false);
  check("rewards", rewards.size(), 1, true);
  check("terminals", terminals.size(), 1, true);
  check("timeouts", timeouts.size(), 1, true);
  check("next_observations", next_observations.size(), obs_dim, false);
  check("infos/qpos", qpos.size(), nq, false);
  check("infos/qvel", qvel.size(), nv, false);
  check("infos/goal", goals.size(), goal_dim, false);
}

std::vector<uint8_t> SynthesizeTimeouts(const std::vector<uint8_t>& terminals,
                                        int max_episode_steps) {
  AFB_CHECK_GT(max_episode_steps, 0);
  std::vector<uint8_t> timeouts(terminals.size(), 0);
  int64_t episode_step = 0;
  for (size_t i = 0; i < terminals.size(); ++i) {
    const bool final_step = episode_step == max_episode_steps - 1;
    timeouts[i] = final_step && !terminals[i] ? 1 : 0;
    // D4RL: reset to 0 at an episode end, then increment on the same step.
    if (terminals[i] || final_step) episode_step = 0;
    ++episode_step;
  }
  return timeouts;
}

std::string HashToHex(uint64_t hash) { return fmt::format("{:016x}", hash); }

uint64_t ContentHash(const OfflineDataset& d) {
  std::string buf;
  const auto floats = [&](const char* key, const std::vector<float>& v, int64_t cols) {
    AppendHashPart(&buf, key, v.data(), v.size() * sizeof(float), d.size, cols);
  };
  const auto bools = [&](const char* key, const std::vector<uint8_t>& v) {
    AppendHashPart(&buf, key, v.data(), v.size(), d.size, 1);
  };
  floats("observations", d.observations, d.obs_dim);
  floats("actions", d.actions, d.act_dim);
  floats("rewards", d.rewards, 1);
  bools("terminals", d.terminals);
  bools("timeouts", d.timeouts);
  floats("next_observations", d.next_observations, d.obs_dim);
  floats("infos/qpos", d.qpos, d.nq);
  floats("infos/qvel", d.qvel, d.nv);
  floats("infos/goal", d.goals, d.goal_dim);
  return Checksum64(buf.data(), buf.size());
}

// --- reading ---

OfflineDataset ReadDatasetCollecting(const std::string& path, const ReadOptions& options,
                                     std::vector<std::string>* problems) {
  OfflineDataset d;
  const auto problem = [&](const std::string& msg) {
    problems->push_back(fmt::format("{}: {}", path, msg));
  };

  // The file: exists, is a file, opens as HDF5.
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    problem("no such file");
    return d;
  }
  if (std::filesystem::is_directory(path, ec)) {
    problem("is a folder, not a dataset file");
    return d;
  }
  std::optional<Hdf5File> file;
  try {
    file.emplace(Hdf5File::OpenRead(path));
  } catch (const Error& e) {
    problems->push_back(e.what());
    return d;
  }

  // Which known keys exist, with their shapes and dtypes. A key whose declared shape the file
  // cannot hold (a damaged or forged header) is reported and left out before anything is
  // allocated for it.
  std::map<std::string, H5DatasetInfo> present;
  for (const KeySpec& spec : kKeys) {
    try {
      if (file->HasDataset(spec.key)) {
        const H5DatasetInfo info = file->Describe(spec.key);
        file->CheckSize(info, spec.element == Element::kFloat ? sizeof(float) : 1);
        present[spec.key] = info;
      } else if (spec.required) {
        problem(fmt::format("missing key '{}'", spec.key));
      }
    } catch (const Error& e) {
      problems->push_back(e.what());
    }
  }

  // N: rows of observations (else rewards); every other key must agree.
  const auto is_array = [&](const char* key) {
    return present.count(key) && !present.at(key).shape.empty();
  };
  const char* n_key = is_array("observations") ? "observations" : "rewards";
  if (!is_array(n_key)) {
    for (const auto& [key, info] : present)
      if (info.shape.empty()) problem(fmt::format("'{}' is a scalar, expected an array", key));
    return d;
  }
  d.size = present.at(n_key).shape[0];
  try {
    const auto attr = file->GetIntAttribute("", kAttrNumTransitions);
    if (attr && *attr != d.size)
      problem(fmt::format("incomplete file: it records {} = {} but '{}' has {} rows",
                          kAttrNumTransitions, *attr, n_key, d.size));
  } catch (const Error& e) {
    problems->push_back(e.what());
  }

  // Shapes and dtypes of each present key; keys that fail are not read.
  std::map<std::string, int64_t> cols;  // usable keys -> columns
  for (const KeySpec& spec : kKeys) {
    if (!present.count(spec.key)) continue;
    const H5DatasetInfo& info = present.at(spec.key);
    const auto& s = info.shape;
    bool ok = true;
    if (s.empty()) {
      problem(fmt::format("'{}' is a scalar, expected an array", spec.key));
      continue;
    }
    if (s[0] != d.size) {
      problem(fmt::format("mismatched N: '{}' has {} rows but '{}' has {}", spec.key, s[0], n_key,
                          d.size));
      ok = false;
    }
    int64_t c = 1;
    if (spec.shape == Shape::kVector) {
      if (!(s.size() == 1 || (s.size() == 2 && s[1] == 1))) {
        problem(fmt::format("'{}' has shape {}, expected ({},)", spec.key, ShapeString(s), s[0]));
        ok = false;
      }
    } else {
      if (s.size() != 2) {
        problem(
            fmt::format("'{}' has shape {}, expected ({}, dim)", spec.key, ShapeString(s), s[0]));
        ok = false;
      } else {
        c = s[1];
      }
    }
    if (spec.element == Element::kFloat && info.kind != H5Kind::kFloat) {
      problem(fmt::format("'{}' has dtype {}, expected float32", spec.key, info.dtype));
      ok = false;
    }
    if (spec.element == Element::kBool && info.kind != H5Kind::kBool &&
        info.kind != H5Kind::kInteger && info.kind != H5Kind::kFloat &&
        info.kind != H5Kind::kEnum) {
      problem(fmt::format("'{}' has dtype {}, expected bool", spec.key, info.dtype));
      ok = false;
    }
    if (ok) cols[spec.key] = c;
  }
  if (cols.count("observations")) d.obs_dim = static_cast<int>(cols.at("observations"));
  if (cols.count("actions")) d.act_dim = static_cast<int>(cols.at("actions"));
  // the task's sizes, from the header alone: a file for another task is not read at all
  bool wrong_task = false;
  if (options.expect_obs_dim > 0 && cols.count("observations") &&
      d.obs_dim != options.expect_obs_dim) {
    problem(fmt::format("'observations' has {} columns, the task's env has {}", d.obs_dim,
                        options.expect_obs_dim));
    wrong_task = true;
  }
  if (options.expect_act_dim > 0 && cols.count("actions") && d.act_dim != options.expect_act_dim) {
    problem(fmt::format("'actions' has {} columns, the task's env has {}", d.act_dim,
                        options.expect_act_dim));
    wrong_task = true;
  }
  if (wrong_task) return d;
  if (cols.count("next_observations") && cols.count("observations") &&
      cols.at("next_observations") != d.obs_dim) {
    problem(fmt::format("'next_observations' has {} columns but 'observations' has {}",
                        cols.at("next_observations"), d.obs_dim));
    cols.erase("next_observations");
  }

  // Read the arrays, checking checksums (afbench files) and finiteness.
  bool read_everything = true;
  for (const KeySpec& spec : kKeys) {
    if (!present.count(spec.key)) continue;
    if (!cols.count(spec.key) || !Wanted(spec.key, options)) {
      read_everything = false;
      continue;
    }
    const int64_t c = cols.at(spec.key);
    const std::string key = spec.key;
    const Target target = TargetFor(key, &d);
    std::vector<float>* fv = target.floats;
    std::vector<uint8_t>* bv = target.bools;
    if (target.dim) *target.dim = static_cast<int>(c);
    try {
      const void* bytes = nullptr;
      size_t nbytes = 0;
      if (fv) {
        fv->resize(d.size * c);
        file->ReadFloats(key, fv->data(), d.size * c);
        bytes = fv->data();
        nbytes = fv->size() * sizeof(float);
      } else {
        bv->resize(d.size);
        file->ReadBools(key, bv->data(), d.size);
        bytes = bv->data();
        nbytes = bv->size();
      }
      if (const auto sum = file->GetStringAttribute(key, kAttrChecksum);
          sum && *sum != HashToHex(Checksum64(bytes, nbytes))) {
        problem(fmt::format("'{}' does not match its checksum (the file was damaged or modified)",
                            key));
      }
      if (fv) {
        if (auto bad = FindNonFinite(key, *fv, static_cast<int>(c))) problem(*bad);
      }
    } catch (const Error& e) {
      problems->push_back(e.what());
      if (fv) fv->clear();
      if (bv) bv->clear();
      read_everything = false;
    }
  }
  if (!options.observations) d.observations.clear();

  // No timeouts key: D4RL's every-max_episode_steps rule.
  if (!present.count("timeouts") && d.terminals.size() == static_cast<size_t>(d.size)) {
    d.timeouts = SynthesizeTimeouts(d.terminals, options.max_episode_steps);
    d.timeouts_synthesized = true;
  }

  // Whole-file content hash (afbench files), when every array was read.
  if (read_everything && !d.timeouts_synthesized) {
    try {
      if (const auto hash = file->GetStringAttribute("", kAttrContentHash);
          hash && *hash != HashToHex(ContentHash(d))) {
        problem(fmt::format("content hash mismatch: file records {}, data gives {}", *hash,
                            HashToHex(ContentHash(d))));
      }
    } catch (const Error& e) {
      problems->push_back(e.what());
    }
  }

  if (options.metadata) ReadMetadata(*file, &d.metadata, problems);
  return d;
}

OfflineDataset ReadDataset(const std::string& path, const ReadOptions& options) {
  std::vector<std::string> problems;
  OfflineDataset d = ReadDatasetCollecting(path, options, &problems);
  if (!problems.empty()) {
    if (problems.size() == 1) throw Error(problems[0]);
    Fail("{} (and {} more problem{}; `afbench dataset validate {}` lists them)", problems[0],
         problems.size() - 1, problems.size() > 2 ? "s" : "", path);
  }
  d.CheckConsistent();
  return d;
}

// --- writing ---

void WriteDataset(const std::string& path, const OfflineDataset& data) {
  // What a complete afbench dataset needs.
  data.CheckConsistent();
  AFB_CHECK(!data.observations.empty() || data.size == 0, "{}: no observations to write", path);
  AFB_CHECK(!data.actions.empty() || data.size == 0, "{}: no actions to write", path);
  const auto recipe = data.metadata.find(kMetaRecipe);
  const auto seed = data.metadata.find(kMetaSeed);
  if (recipe == data.metadata.end() || !std::holds_alternative<std::string>(recipe->second))
    Fail("{}: cannot write a dataset without metadata '{}' (a string)", path, kMetaRecipe);
  if (seed == data.metadata.end() || !std::holds_alternative<int64_t>(seed->second))
    Fail("{}: cannot write a dataset without metadata '{}' (an integer)", path, kMetaSeed);
  // Never write a file that would not load.
  const std::pair<const char*, const std::vector<float>*> arrays[] = {
      {"observations", &data.observations}, {"actions", &data.actions},
      {"rewards", &data.rewards},           {"next_observations", &data.next_observations},
      {"infos/qpos", &data.qpos},           {"infos/qvel", &data.qvel},
      {"infos/goal", &data.goals}};
  for (const auto& [key, v] : arrays) {
    const int cols = static_cast<int>(data.size > 0 ? v->size() / data.size : 1);
    if (auto bad = FindNonFinite(key, *v, cols)) Fail("{}: refusing to write: {}", path, *bad);
  }
  Metadata meta = data.metadata;
  meta[kMetaVersion] = std::string(AFB_VERSION);

  AtomicPath target(path);
  {
    Hdf5File f = Hdf5File::Create(target.tmp_path());
    const int64_t n = data.size;
    // Arrays, each with its checksum.
    const auto floats = [&](const char* key, const std::vector<float>& v, int64_t cols,
                            bool vector) {
      if (v.empty() && n > 0) return;
      f.WriteFloats(key, v.data(),
                    vector ? std::vector<int64_t>{n} : std::vector<int64_t>{n, cols});
      f.SetAttribute(key, kAttrChecksum, HashToHex(Checksum64(v.data(), v.size() * sizeof(float))));
    };
    const auto bools = [&](const char* key, const std::vector<uint8_t>& v) {
      f.WriteBools(key, v.data(), n);
      f.SetAttribute(key, kAttrChecksum, HashToHex(Checksum64(v.data(), v.size())));
    };
    floats("observations", data.observations, data.obs_dim, false);
    floats("actions", data.actions, data.act_dim, false);
    floats("rewards", data.rewards, 1, true);
    bools("terminals", data.terminals);
    bools("timeouts", data.timeouts);
    if (!data.next_observations.empty())
      floats("next_observations", data.next_observations, data.obs_dim, false);
    if (!data.qpos.empty()) floats("infos/qpos", data.qpos, data.nq, false);
    if (!data.qvel.empty()) floats("infos/qvel", data.qvel, data.nv, false);
    if (!data.goals.empty()) floats("infos/goal", data.goals, data.goal_dim, false);

    // Metadata, with nested groups from the "a/b" keys.
    for (const auto& [name, value] : meta) {
      const std::string key = "metadata/" + name;
      if (const auto* s = std::get_if<std::string>(&value)) f.WriteString(key, *s);
      if (const auto* i = std::get_if<int64_t>(&value)) f.WriteInt(key, *i);
      if (const auto* x = std::get_if<double>(&value)) f.WriteDouble(key, *x);
      if (const auto* a = std::get_if<FloatArray>(&value)) {
        int64_t count = 1;
        for (int64_t dim : a->shape) count *= dim;
        AFB_CHECK_EQ(count, static_cast<int64_t>(a->values.size()), "metadata '{}'", name);
        f.WriteFloats(key, a->values.data(), a->shape);
      }
    }

    // Completeness: N and the content hash on the root group.
    f.SetAttribute("", kAttrNumTransitions, n);
    f.SetAttribute("", kAttrContentHash, HashToHex(ContentHash(data)));
    f.Close();
  }
  target.Commit();
}

}  // namespace afb::data
