// A temp folder with its own dataset and planner caches, and the afbench binary run inside it.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include "tests/run_command.h"

namespace afb::testing_util {

struct Sandbox {
  std::filesystem::path root;
  explicit Sandbox(const std::string& name) {
    root = std::filesystem::temp_directory_path() /
           ("afb_run_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(root);
    std::filesystem::create_directories(root);
  }
  ~Sandbox() { std::filesystem::remove_all(root); }
  std::string Env() const {
    return "AFBENCH_DATA=" + (root / "data").string() +
           " AFBENCH_CACHE=" + (root / "cache").string() +
           " D4RL_DATASET_DIR=" + (root / "d4rl").string() + " ";
  }
  CommandResult Cli(const std::string& args) const {
    return RunCommand(Env() + AFB_BINARY + " " + args);
  }
  std::string Out() const { return (root / "runs").string(); }
};

}  // namespace afb::testing_util
