#pragma once
// The libFuzzer entry functions, one per target. libFuzzer's LLVMFuzzerTestOneInput calls them
// (fuzz_main_*.cpp, built by tests/fuzz/run); the normal test run calls them on every input
// of tests/fuzz/corpus/<target>/ and tests/fuzz/regressions/<target>/ (test_regressions.cpp).
// Each returns normally for any input it handles as promised (refusing bad input with
// chimera::Error is fine) and throws or aborts when a promise is broken.
#include <cstddef>
#include <cstdint>
#include <vector>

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

/// Bytes -> HybridWorld::restoreSnapshot of a small world (the first byte's bit 0: reseal the
/// checksum first, so mutations reach the parser). A refusal (chimera::Error) must leave the
/// world's stateHash and saved bytes unchanged; an accepted snapshot must save back to itself
/// and step to finite states.
void fuzzSnapshot(const std::uint8_t* data, std::size_t size);
/// The seed of the snapshot target: flag byte 1 and a real snapshot of a mixed scene (ground,
/// ledge, a rigid box, a cluster, a freed slot, a pinned rope, a joint, an ignored pair, a
/// queued switch). tests/fuzz/corpus/snapshot/seed0.bin holds it (test_regressions.cpp checks).
std::vector<std::uint8_t> snapshotSeed();

}  // namespace chimera::fuzz
