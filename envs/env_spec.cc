// EnvSpec lookup: builds the task, compiles its model once per name, caches the spec.
#include "envs/env_spec.h"

#include <map>
#include <mutex>

#include "envs/model_loader.h"
#include "envs/tasks/task.h"

namespace afb::envs {

EnvSpec MakeEnvSpec(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, EnvSpec> cache;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (auto it = cache.find(name); it != cache.end()) return it->second;
  }
  std::unique_ptr<Task> task = MakeTask(name, EnvOptions{});
  const ModelPtr model = LoadModelFromXml(task->ModelXml(), name);
  task->Bind(model.get());
  const std::lock_guard<std::mutex> lock(mutex);
  return cache.emplace(name, task->spec()).first->second;
}

}  // namespace afb::envs
