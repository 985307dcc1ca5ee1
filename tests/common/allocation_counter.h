#pragma once
// Counts every call of the global operator new in the test executable that includes it. Include
// it in exactly one file of an executable of its own (replacing operator new is global). Under
// ASan the sanitizer owns operator new: nothing is replaced and kCountsAllocations is false.
#include <atomic>
#include <cstdlib>
#include <new>

namespace chimera::test {
inline std::atomic<long> allocations{0};
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kCountsAllocations = false;
#else
inline constexpr bool kCountsAllocations = true;
#endif
}  // namespace chimera::test

#if !defined(__SANITIZE_ADDRESS__)
void* operator new(std::size_t n) {
  ++chimera::test::allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
#endif
