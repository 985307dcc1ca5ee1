// libFuzzer's entry point for one target, chosen by CHIMERA_FUZZ_TARGET (scene_loader,
// hybrid_world, bridge or snapshot): hands the bytes to the entry function of fuzz_entries.h.
#include "fuzz_entries.h"

#define CHIMERA_FUZZ_CAT2(a, b) a##b
#define CHIMERA_FUZZ_CAT(a, b) CHIMERA_FUZZ_CAT2(a, b)
#define CHIMERA_FUZZ_ENTRY_scene_loader fuzzSceneLoader
#define CHIMERA_FUZZ_ENTRY_hybrid_world fuzzHybridWorld
#define CHIMERA_FUZZ_ENTRY_bridge fuzzBridge
#define CHIMERA_FUZZ_ENTRY_snapshot fuzzSnapshot

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  chimera::fuzz::CHIMERA_FUZZ_CAT(CHIMERA_FUZZ_ENTRY_, CHIMERA_FUZZ_TARGET)(data, size);
  return 0;
}
