#pragma once
// core::ParallelFor(range, body): tbb::parallel_for(range, body), and in a
// ThreadSanitizer build (-DHDPV_TSAN=ON) also the happens-before edges that
// TSan cannot see inside Debian's uninstrumented libtbb: everything the
// calling thread did before the loop happens before each body, and each body
// happens before everything after the loop. Two bodies of one loop stay
// unordered, so a race between them is still reported. (The hand-off of
// TBB's own task objects is left to tests/tsan.supp's race_top lines.)
#include <tbb/parallel_for.h>

#if defined(__SANITIZE_THREAD__)
#include <sanitizer/tsan_interface.h>
#define HDPV_TSAN_ANNOTATIONS 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#include <sanitizer/tsan_interface.h>
#define HDPV_TSAN_ANNOTATIONS 1
#endif
#endif

namespace hdpv::core {

template <typename Range, typename Body>
void ParallelFor(const Range& range, const Body& body) {
#ifdef HDPV_TSAN_ANNOTATIONS
  char before = 0, after = 0;  // only their addresses matter
  __tsan_release(&before);
  tbb::parallel_for(range, [&](const Range& r) {
    __tsan_acquire(&before);
    body(r);
    __tsan_release(&after);
  });
  __tsan_acquire(&after);
#else
  tbb::parallel_for(range, body);
#endif
}

}  // namespace hdpv::core
