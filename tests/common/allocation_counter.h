#pragma once
// Counts every heap allocation of the test executable that includes it: malloc, calloc, realloc,
// the aligned allocators and operator new (which allocates through malloc), from our code, the
// standard library and shared libraries alike, and, when the including file defines
// CHIMERA_COUNT_BULLET_ALLOCATIONS before including it, Bullet's btAlignedAlloc separately
// (installCountingBulletAllocator, to call before any Bullet world is built). Include it in
// exactly one file of an executable of its own: the functions it defines are global.
//
// How it counts:
//   - normal builds: the executable defines malloc, free, calloc, realloc, memalign,
//     aligned_alloc and posix_memalign, which the dynamic linker resolves before glibc's for
//     every library; each counts, then forwards to glibc's __libc_* implementation.
//   - under AddressSanitizer, which owns malloc (defining it would bypass ASan's allocator), the
//     counter is ASan's allocation hook, __sanitizer_install_malloc_and_free_hooks, called for
//     every allocation ASan serves (malloc, calloc, realloc, new, aligned ones).
// Either way `allocations` counts them all; kCountingMethod names the method in messages.
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>
// The compiler's mm_malloc.h (pulled in by Eigen's SSE headers) redeclares posix_memalign
// without glibc's noexcept; clang++ accepts that only while no declaration of ours precedes it,
// so it comes first.
#if __has_include(<mm_malloc.h>)
#include <mm_malloc.h>
#endif

#if defined(__SANITIZE_ADDRESS__)
#define CHIMERA_ALLOCATIONS_VIA_ASAN_HOOKS 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CHIMERA_ALLOCATIONS_VIA_ASAN_HOOKS 1
#endif
#endif

namespace chimera::test {
/// Heap allocations so far (every allocator entry point).
inline std::atomic<long> allocations{0};
/// Allocations Bullet made through btAlignedAlloc (also included in `allocations`).
inline std::atomic<long> bulletAllocations{0};
#if defined(CHIMERA_ALLOCATIONS_VIA_ASAN_HOOKS)
inline constexpr const char* kCountingMethod = "ASan malloc hooks";
#else
inline constexpr const char* kCountingMethod = "interposed malloc family";
#endif
}  // namespace chimera::test

#if defined(CHIMERA_ALLOCATIONS_VIA_ASAN_HOOKS)

extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*mallocHook)(const volatile void*,
                                                                            std::size_t),
                                                         void (*freeHook)(const volatile void*));

namespace chimera::test {
inline void countAllocation(const volatile void*, std::size_t) {
  ++allocations;
}
inline void ignoreFree(const volatile void*) {}
// Installed before main (static initialisation of this executable). ASan returns 0 when it
// cannot install them: then the counter would be blind, so the program stops right away.
inline const bool kHooksInstalled = [] {
  if (!__sanitizer_install_malloc_and_free_hooks(countAllocation, ignoreFree)) std::abort();
  return true;
}();
}  // namespace chimera::test

#else

#include <malloc.h>
#include <stdlib.h>

// Same signatures (noexcept, as glibc declares them) as <stdlib.h> and <malloc.h>.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) noexcept {
  ++chimera::test::allocations;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  ++chimera::test::allocations;
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) noexcept {
  ++chimera::test::allocations;
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) noexcept {
  ++chimera::test::allocations;
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) noexcept {
  ++chimera::test::allocations;
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) noexcept {
  ++chimera::test::allocations;
  void* p = __libc_memalign(alignment, n);
  if (!p && n) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void free(void* p) noexcept {
  __libc_free(p);
}
}

#endif

#if defined(CHIMERA_COUNT_BULLET_ALLOCATIONS)
#include <LinearMath/btAlignedAllocator.h>

namespace chimera::test {
inline void* countingBulletAlloc(std::size_t n) {
  ++bulletAllocations;
  return std::malloc(n);
}
inline void countingBulletFree(void* p) {
  std::free(p);
}
/// Routes Bullet's allocations through the counter; call before any Bullet object exists
/// (Bullet frees what it allocated with the same functions, and both end in malloc / free).
inline void installCountingBulletAllocator() {
  btAlignedAllocSetCustom(countingBulletAlloc, countingBulletFree);
}
}  // namespace chimera::test
#endif
