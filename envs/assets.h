// MJCF models embedded into the binary at build time (envs/embed_assets.cmake).
#pragma once

#include <string_view>
#include <vector>

namespace afb::envs {

struct EmbeddedAsset {
  std::string_view name;  // file name in envs/assets/, e.g. "hopper.xml"
  std::string_view xml;   // file contents
};

// Every embedded asset (defined in the generated embedded_assets.cc).
const std::vector<EmbeddedAsset>& EmbeddedAssets();
// The contents of one asset; throws afb::Error listing the embedded names.
std::string_view AssetXml(std::string_view name);

}  // namespace afb::envs
