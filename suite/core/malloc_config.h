// Keeps freed memory in the process: large per-call buffers (Eigen GEMM packing, batches) stop
// paying first-touch page faults on every call (platform.md, measured performance traps).
#pragma once

#include <malloc.h>

namespace afb {

inline void ConfigureMalloc() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
}

}  // namespace afb
