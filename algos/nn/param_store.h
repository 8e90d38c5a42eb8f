// ParamStore: all parameters of one network in one flat buffer, with named views.
//
// Gradients use the same layout (one flat buffer of the same size), and so do the Adam moments
// (nn/optim.h). Layers hold only ParamSlice handles (offset + shape), so one network definition
// runs on any store with the same layout: the online critic and its Polyak target share layers.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"

namespace afb::nn {

template <typename T>
using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;  // column-major; columns = samples
template <typename T>
using MatRef = Eigen::Ref<Mat<T>>;
template <typename T>
using CMatRef = Eigen::Ref<const Mat<T>>;
template <typename T>
using MatMap = Eigen::Map<Mat<T>>;
template <typename T>
using CMatMap = Eigen::Map<const Mat<T>>;

// An empty matrix to pass as `dx` when the input gradient is not needed.
template <typename T>
MatRef<T> NoInputGrad() {
  static Mat<T> empty;  // never written: every Backward checks dx.size() first
  return MatRef<T>(empty);
}

// Where one parameter tensor lives in the flat buffer: a (rows x cols) column-major block.
struct ParamSlice {
  int64_t offset = 0;
  int rows = 0;
  int cols = 0;
  int64_t size() const { return int64_t{rows} * cols; }
};

template <typename T>
class ParamStore {
 public:
  using Buffer = std::vector<T, Eigen::aligned_allocator<T>>;
  struct Entry {
    std::string name;
    ParamSlice slice;
  };

  // Registers a (rows x cols) tensor; only before Allocate().
  ParamSlice Add(std::string name, int rows, int cols) {
    AFB_CHECK(!allocated(), "ParamStore::Add('{}') after Allocate()", name);
    AFB_CHECK(rows > 0 && cols > 0, "parameter '{}' has shape {}x{}", name, rows, cols);
    for (const Entry& e : entries_) AFB_CHECK(e.name != name, "duplicate parameter '{}'", name);
    ParamSlice s{size_, rows, cols};
    entries_.push_back({std::move(name), s});
    size_ += s.size();
    return s;
  }

  // Allocates (and zeroes) parameters and gradients; the layout is fixed from here on.
  void Allocate() {
    params_.assign(size_, T(0));
    grads_.assign(size_, T(0));
  }
  bool allocated() const { return !entries_.empty() && int64_t(params_.size()) == size_; }

  MatMap<T> Param(const ParamSlice& s) {
    return MatMap<T>(params_.data() + s.offset, s.rows, s.cols);
  }
  CMatMap<T> Param(const ParamSlice& s) const {
    return CMatMap<T>(params_.data() + s.offset, s.rows, s.cols);
  }
  MatMap<T> Grad(const ParamSlice& s) {
    return MatMap<T>(grads_.data() + s.offset, s.rows, s.cols);
  }
  CMatMap<T> Grad(const ParamSlice& s) const {
    return CMatMap<T>(grads_.data() + s.offset, s.rows, s.cols);
  }

  T* params() { return params_.data(); }
  const T* params() const { return params_.data(); }
  T* grads() { return grads_.data(); }
  const T* grads() const { return grads_.data(); }
  int64_t size() const { return size_; }
  const std::vector<Entry>& entries() const { return entries_; }

  // The entry called `name`, or an afb::Error listing what exists.
  const Entry& Find(std::string_view name) const {
    for (const Entry& e : entries_)
      if (e.name == name) return e;
    std::string names;
    for (const Entry& e : entries_) names += (names.empty() ? "" : ", ") + e.name;
    Fail("no parameter '{}' (have: {})", name, names);
  }

  void ZeroGrad() { std::fill(grads_.begin(), grads_.end(), T(0)); }

  bool SameLayout(const ParamStore& other) const {
    if (entries_.size() != other.entries_.size() || size_ != other.size_) return false;
    for (size_t i = 0; i < entries_.size(); ++i) {
      const auto &a = entries_[i], &b = other.entries_[i];
      if (a.name != b.name || a.slice.offset != b.slice.offset || a.slice.rows != b.slice.rows ||
          a.slice.cols != b.slice.cols)
        return false;
    }
    return true;
  }

  // Copies parameter values from a store of the same layout (target-network initialisation).
  void CopyParamsFrom(const ParamStore& other) {
    AFB_CHECK(SameLayout(other), "CopyParamsFrom: parameter layouts differ");
    params_ = other.params_;
  }

 private:
  std::vector<Entry> entries_;
  int64_t size_ = 0;
  Buffer params_;
  Buffer grads_;
};

}  // namespace afb::nn
