// Loading MJCF text into an mjModel through MuJoCo's virtual file system (no files on disk).
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>
#include <string_view>

namespace afb::envs {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Compiles `xml` (named `name` in messages, e.g. "hopper"); throws afb::Error with MuJoCo's
// message on failure. Serialized internally: MuJoCo 2.2's XML parser is not thread-safe.
ModelPtr LoadModelFromXml(std::string_view xml, const std::string& name);

}  // namespace afb::envs
