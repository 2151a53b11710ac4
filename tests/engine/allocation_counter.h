// Counts every heap allocation of the test executable that includes this header (operator new
// and Eigen's aligned buffers both end in malloc), to prove that a loop allocates nothing: read
// g_allocations before and after. Left out under AddressSanitizer, which owns malloc; then
// PHRI_COUNT_ALLOCATIONS is not defined. Include it in one file of an executable only: it
// defines malloc and its kin.
#pragma once

#include <Eigen/Core>  // declares posix_memalign (mm_malloc.h) before it is defined below
#include <atomic>
#include <cstddef>
#include <cstdlib>

#if !defined(__SANITIZE_ADDRESS__)
#define PHRI_COUNT_ALLOCATIONS 1
namespace {
std::atomic<long> g_allocations{0};
}
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void* malloc(size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
int posix_memalign(void** out, size_t alignment, size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  *out = __libc_memalign(alignment, n);
  return *out != nullptr ? 0 : 12;  // ENOMEM
}
void* aligned_alloc(size_t alignment, size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
void* memalign(size_t alignment, size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
}
#endif
