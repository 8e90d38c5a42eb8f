// Reader for the golden files written by tests/golden/make_golden.py (see its docstring).
#pragma once

#include <map>
#include <string>

#include "algos/nn/param_store.h"
#include "core/atomic_file.h"
#include "core/binary_io.h"

namespace afb::nn::testing {

class GoldenFile {
 public:
  explicit GoldenFile(const std::string& name) {
    path_ = std::string(AFB_SOURCE_DIR) + "/tests/golden/" + name;
    const std::string data = ReadFile(path_);
    BinaryReader r(data, path_);
    char magic[8];
    r.GetBytes(magic, 8);
    AFB_CHECK(std::string(magic, 8) == "AFBGOLD1", "{}: not a golden file", path_);
    const auto n = r.Get<uint32_t>();
    for (uint32_t i = 0; i < n; ++i) {
      std::string key(r.Get<uint32_t>(), '\0');
      r.GetBytes(key.data(), key.size());
      const auto rows = r.Get<uint32_t>(), cols = r.Get<uint32_t>();
      Mat<float> m(rows, cols);
      r.GetBytes(m.data(), sizeof(float) * rows * cols);
      tensors_[key] = m;
    }
  }
  const Mat<float>& operator[](const std::string& key) const {
    auto it = tensors_.find(key);
    AFB_CHECK(it != tensors_.end(), "{}: no tensor '{}'", path_, key);
    return it->second;
  }
  template <typename T>
  Mat<T> Get(const std::string& key) const {
    return (*this)[key].template cast<T>();
  }

 private:
  std::string path_;
  std::map<std::string, Mat<float>> tensors_;
};

}  // namespace afb::nn::testing
