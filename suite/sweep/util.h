// Small helpers the sweep files share: the JSON type of the sweep's files, the time, the host,
// the environment, the core count, and index lists in Slurm's notation.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace afb::sweep {

// sweep.json, the state files and slurm/jobs.json keep their keys in the order written.
using json = nlohmann::ordered_json;

// The local time, as 2024-05-01T12:30:00.
std::string Now();
// This machine's host name, up to the first dot.
std::string ShortHostname();
// An environment variable's value ("" when unset).
std::string Env(const char* name);
// The cores online (at least 1).
int Cores();
// "0-3,5" for {0, 1, 2, 3, 5} (a Slurm --array list).
std::string Ranges(const std::vector<int>& sorted);

}  // namespace afb::sweep
