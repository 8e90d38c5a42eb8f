// One matrix-product entry point for the layers: C = op(A) op(B), or C += op(A) op(B).
//
// float products go to oneDNN's sgemm (Debian's libdnnl, JIT AVX-512/AVX2 kernels): AF-Guide's
// online loop runs 1.27-1.55x faster with it than with Eigen's kernel, AFDT training 1.24x
// (reports/bench/online-speed.md, suite/bench/online_gemm_ab.sh; nn_bench's onednn:0/1 rows
// time single layers and SAC updates on both). double products (the finite-difference checks)
// stay on Eigen. Every call is single-threaded: afbench spreads work
// over threads by whole networks or fixed tasks, so results never depend on the thread count.
//
// The backend is a process-wide switch (SetGemmBackend), so a benchmark can time both in one
// run and a computation that must reproduce an older build bit for bit (the committed behavior
// policies were trained on Eigen's kernel) can pin it.
#pragma once

#include <atomic>
#include <cstdlib>
#include <string>
#include <string_view>
#include <type_traits>

#include "algos/nn/param_store.h"

#ifdef AFB_HAVE_DNNL
#include <omp.h>
#include <oneapi/dnnl/dnnl.h>
#endif

namespace afb::nn {

enum class GemmBackend { kEigen, kDnnl };

// Default: oneDNN when built with it; the environment variable AFB_GEMM=eigen overrides.
inline std::atomic<GemmBackend>& GemmBackendFlag() {
  static std::atomic<GemmBackend> flag{[] {
#ifdef AFB_HAVE_DNNL
    const char* e = std::getenv("AFB_GEMM");
    return e && std::string_view(e) == "eigen" ? GemmBackend::kEigen : GemmBackend::kDnnl;
#else
    return GemmBackend::kEigen;
#endif
  }()};
  return flag;
}
inline GemmBackend CurrentGemmBackend() {
  return GemmBackendFlag().load(std::memory_order_relaxed);
}
inline bool GemmBackendAvailable(GemmBackend b) {
#ifdef AFB_HAVE_DNNL
  return true;
#else
  return b == GemmBackend::kEigen;
#endif
}
inline const char* GemmBackendsAvailable() {
#ifdef AFB_HAVE_DNNL
  return "eigen, onednn";
#else
  return "eigen";
#endif
}
// Returns false (and changes nothing) when asked for oneDNN in a build without it.
inline bool SetGemmBackend(GemmBackend b) {
  if (!GemmBackendAvailable(b)) return false;
  GemmBackendFlag().store(b);
  return true;
}
inline const char* GemmBackendName(GemmBackend b) {
  return b == GemmBackend::kDnnl ? "onednn" : "eigen";
}
// "eigen" or "onednn"; false for anything else.
inline bool ParseGemmBackend(std::string_view name, GemmBackend* b) {
  if (name == "eigen")
    *b = GemmBackend::kEigen;
  else if (name == "onednn")
    *b = GemmBackend::kDnnl;
  else
    return false;
  return true;
}
// For cache keys of trained models: empty for Eigen (the keys made before oneDNN stay valid).
inline std::string GemmKeySuffix() {
  return CurrentGemmBackend() == GemmBackend::kEigen ? "" : " gemm=onednn";
}

// Restores the previous backend when it goes out of scope.
class ScopedGemmBackend {
 public:
  explicit ScopedGemmBackend(GemmBackend b) : prev_(CurrentGemmBackend()) { SetGemmBackend(b); }
  ~ScopedGemmBackend() { SetGemmBackend(prev_); }
  ScopedGemmBackend(const ScopedGemmBackend&) = delete;
  ScopedGemmBackend& operator=(const ScopedGemmBackend&) = delete;

 private:
  GemmBackend prev_;
};

// C (m x n) = op(A) op(B)  [accumulate: C += op(A) op(B)], op(X) = X or X^T (ta / tb).
// Operands are column-major views with unit inner stride (blocks of rows or columns are fine).
template <typename T>
void Gemm(CMatRef<T> A, bool ta, CMatRef<T> B, bool tb, MatRef<T> C, bool accumulate) {
  const Eigen::Index m = C.rows(), n = C.cols(), k = ta ? A.rows() : A.cols();
  AFB_CHECK((ta ? A.cols() : A.rows()) == m && (tb ? B.rows() : B.cols()) == n &&
                (tb ? B.cols() : B.rows()) == k,
            "Gemm shapes: op(A) {}x{}, op(B) {}x{}, C {}x{}", ta ? A.cols() : A.rows(), k,
            tb ? B.cols() : B.rows(), tb ? B.rows() : B.cols(), m, n);
  if (m == 0 || n == 0) return;
#ifdef AFB_HAVE_DNNL
  if constexpr (std::is_same_v<T, float>) {
    if (CurrentGemmBackend() == GemmBackend::kDnnl && k > 0) {
      // oneDNN is row-major: the column-major C (m x n) is its row-major C^T (n x m), and
      // C^T = op(B)^T op(A)^T, whose row-major operands are B and A as stored.
      const int threads = omp_get_max_threads();
      if (threads != 1) omp_set_num_threads(1);  // this thread's OpenMP setting only
      const dnnl_status_t st = dnnl_sgemm(tb ? 'T' : 'N', ta ? 'T' : 'N', n, m, k, 1.0f, B.data(),
                                          B.outerStride(), A.data(), A.outerStride(),
                                          accumulate ? 1.0f : 0.0f, C.data(), C.outerStride());
      if (threads != 1) omp_set_num_threads(threads);
      AFB_CHECK(st == dnnl_success, "oneDNN sgemm failed (status {})", int(st));
      return;
    }
  }
#endif
  if (ta && tb) {
    if (accumulate)
      C.noalias() += A.transpose() * B.transpose();
    else
      C.noalias() = A.transpose() * B.transpose();
  } else if (ta) {
    if (accumulate)
      C.noalias() += A.transpose() * B;
    else
      C.noalias() = A.transpose() * B;
  } else if (tb) {
    if (accumulate)
      C.noalias() += A * B.transpose();
    else
      C.noalias() = A * B.transpose();
  } else {
    if (accumulate)
      C.noalias() += A * B;
    else
      C.noalias() = A * B;
  }
}

}  // namespace afb::nn
