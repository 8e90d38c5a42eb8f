// Parameter files: magic "AFBNNPAR", version, a caller-chosen config string (architecture and
// sizes, compared on load), the layout (name, rows, cols per entry) and the values; checksummed
// by afb::SaveBinaryFile. A truncated, corrupted or mismatching file is rejected with a message
// naming the file and what differs.
#pragma once

#include <string>

#include "algos/nn/param_store.h"
#include "core/binary_io.h"

namespace afb::nn {

inline constexpr char kParamFileMagic[] = "AFBNNPAR";
inline constexpr uint32_t kParamFileVersion = 1;

// Appends the layout and values of `ps` to a payload (for checkpoints that hold several stores).
template <typename T>
void WriteParams(const ParamStore<T>& ps, BinaryWriter* w);
// Reads what WriteParams wrote into `ps`, which must have the same layout.
template <typename T>
void ReadParams(BinaryReader* r, ParamStore<T>* ps);

// Whole-file forms. `config` describes the network ("mlp 17-256-256-12 relu"); Load checks it.
template <typename T>
void SaveParams(const std::string& path, const std::string& config, const ParamStore<T>& ps);
template <typename T>
void LoadParams(const std::string& path, const std::string& config, ParamStore<T>* ps);

}  // namespace afb::nn
