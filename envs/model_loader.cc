#include "envs/model_loader.h"

#include <cstring>
#include <mutex>

#include "suite/core/error.h"

namespace afb::envs {

ModelPtr LoadModelFromXml(std::string_view xml, const std::string& name) {
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);

  // put the text into a one-file VFS (the struct is ~2 MB: heap, not stack)
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const std::string file = name + ".xml";
  const int made = mj_makeEmptyFileVFS(vfs.get(), file.c_str(), static_cast<int>(xml.size()));
  AFB_CHECK_EQ(made, 0, "MuJoCo VFS could not hold {}", file);
  const int index = mj_findFileVFS(vfs.get(), file.c_str());
  AFB_CHECK_GE(index, 0, "MuJoCo VFS lost {}", file);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());

  // compile
  char error[1024] = "";
  mjModel* m = mj_loadXML(file.c_str(), vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (!m) Fail("MuJoCo could not compile the embedded model '{}': {}", name, error);
  return ModelPtr(m);
}

}  // namespace afb::envs
