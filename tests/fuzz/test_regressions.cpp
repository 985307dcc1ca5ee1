// Replays every input of tests/fuzz/corpus/<target>/ (the seed corpus) and
// tests/fuzz/regressions/<target>/ (inputs libFuzzer found crashing, saved by tests/fuzz/run)
// through the same entry functions the fuzzers call, built here without libFuzzer: a fixed
// crash stays fixed, and the entry functions themselves run in every test run.
#include "fuzz_entries.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#ifndef CHIMERA_FUZZ_DIR
#error "CHIMERA_FUZZ_DIR must name tests/fuzz"
#endif

namespace chimera::fuzz {
namespace {

using Entry = void (*)(const std::uint8_t*, std::size_t);

// Runs every file of corpus/<target> and regressions/<target>; returns how many.
int replay(const char* target, Entry entry) {
  int n = 0;
  for (const char* kind : {"corpus", "regressions"}) {
    const std::filesystem::path dir = std::filesystem::path(CHIMERA_FUZZ_DIR) / kind / target;
    if (!std::filesystem::exists(dir)) continue;
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.is_regular_file() && e.path().filename() != "README.md") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      SCOPED_TRACE(f.string());
      std::ifstream in(f, std::ios::binary);
      const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                    std::istreambuf_iterator<char>());
      EXPECT_NO_THROW(entry(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
      ++n;
    }
  }
  return n;
}

TEST(FuzzRegressions, SceneLoaderInputs) {
  EXPECT_GT(replay("scene_loader", fuzzSceneLoader), 0);
}
TEST(FuzzRegressions, HybridWorldInputs) {
  EXPECT_GT(replay("hybrid_world", fuzzHybridWorld), 0);
}
TEST(FuzzRegressions, BridgeInputs) {
  EXPECT_GT(replay("bridge", fuzzBridge), 0);
}

}  // namespace
}  // namespace chimera::fuzz
