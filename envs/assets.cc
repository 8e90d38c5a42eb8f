#include "envs/assets.h"

#include <string>

#include "core/error.h"

namespace afb::envs {

std::string_view AssetXml(std::string_view name) {
  std::string known;
  for (const EmbeddedAsset& a : EmbeddedAssets()) {
    if (a.name == name) return a.xml;
    known += known.empty() ? "" : ", ";
    known += a.name;
  }
  Fail("no embedded asset '{}' (embedded: {})", name, known);
}

}  // namespace afb::envs
