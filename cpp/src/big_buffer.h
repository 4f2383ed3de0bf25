// Internal: large buffers (texture images, the packed mesh colors) faulted in by every thread.
// A fresh buffer is page-faulted (the kernel clears each 4 KiB page) as it is first written;
// std::vector's own zero fill or copy does that on one thread. On spot at r = 6 the pack's 520 MB
// of output (the 200 MB level-0 image, the 192 MB colors copy, the coarser levels) made its
// system time (0.2 s of 0.5 s CPU) and most of its serial part. madvise(MADV_POPULATE_WRITE)
// (Linux 5.14+) faults a range in without writing it, so the threads fault disjoint 2 MiB
// pieces in parallel first; the assign or copy after it then only writes. Where the call is not
// known or fails, nothing happens and the assign faults as before: contents never depend on it.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "parallel.h"

namespace meshcolors {

// Advises [data, data + bytes) for transparent huge pages (MADV_HUGEPAGE; Linux, where THP is
// "always" or "madvise") before anything touches it, for large scratch buffers written once and
// freed soon after: a 2 MiB page is faulted and cleared at once instead of 512 4 KiB ones, each
// with its own fault and accounting. On spot at density, fit's r, mass, p and Ap (180 MB; 1
// thread, this machine's THP "madvise"): best CPU 0.311..0.326 -> 0.277..0.291 s, system time
// ~76 -> ~44 ms per call (/usr/bin/time over 5 calls). Only the 2 MiB-aligned pieces inside the
// range can become huge pages; where the call is not known, fails or the kernel has no huge
// page free, the range keeps 4 KiB pages: contents never depend on it.
inline void advise_huge_pages(void* data, size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t(2) << 20, kPage = 4096;
  if (bytes < 4 * kHuge) return;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(data) + kPage - 1) & ~(kPage - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) & ~(kPage - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data, (void)bytes;
#endif
}

// v.reserve(n) (v is emptied), its pages faulted in by `threads` threads when n * sizeof(T) is at
// least 8 MiB. The caller then fills v (assign, insert): its values are the caller's alone.
template <class T>
void reserve_faulted(std::vector<T>& v, size_t n, int threads) {
  v.clear();
  v.reserve(n);
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  constexpr uintptr_t kPiece = uintptr_t(2) << 20, kPage = 4096;
  const size_t bytes = n * sizeof(T);
  if (bytes < 4 * kPiece) return;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(v.data()) + kPage - 1) & ~(kPage - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(v.data()) + bytes) & ~(kPage - 1);
  if (end <= begin) return;
  // One fault per 2 MiB instead of 512 where huge pages are granted (advise_huge_pages).
  advise_huge_pages(v.data(), bytes);
  const size_t pieces = (end - begin + kPiece - 1) / kPiece;
  parallel_for(pieces, 1, threads, [&](size_t p0, size_t p1) {
    const uintptr_t a = begin + p0 * kPiece, b = std::min<uintptr_t>(end, begin + p1 * kPiece);
    madvise(reinterpret_cast<void*>(a), b - a, MADV_POPULATE_WRITE);  // failure: the assign faults
  });
#else
  (void)threads;
#endif
}

}  // namespace meshcolors
