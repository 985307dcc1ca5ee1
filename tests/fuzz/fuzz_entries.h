#pragma once
// The libFuzzer entry functions, one per target. libFuzzer's LLVMFuzzerTestOneInput calls them
// (fuzz_main_*.cpp, built by tests/fuzz/run); the normal test run calls them on every input
// of tests/fuzz/corpus/<target>/ and tests/fuzz/regressions/<target>/ (test_regressions.cpp).
// Each returns normally for any input it handles as promised (refusing bad input with
// chimera::Error is fine) and throws or aborts when a promise is broken.
#include <cstddef>
#include <cstdint>

namespace chimera::fuzz {

/// Bytes -> JSON text -> scene (parseScene); a loaded scene is stepped in hybrid mode and its
/// measures must be finite. Any exception other than chimera::Error escapes.
void fuzzSceneLoader(const std::uint8_t* data, std::size_t size);

/// Bytes -> a sequence of HybridWorld calls (api_driver.h, every property checked), then the
/// same bytes replayed: the final stateHash must be equal.
void fuzzHybridWorld(const std::uint8_t* data, std::size_t size);

/// Bytes -> a shape, mass properties and cluster settings -> cluster template (its mass, centre
/// of mass and inertia must be the body's) -> rigid -> cluster -> rigid round trip (momenta and
/// velocities must come back within float rounding).
void fuzzBridge(const std::uint8_t* data, std::size_t size);

}  // namespace chimera::fuzz
