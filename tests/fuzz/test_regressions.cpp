// Replays every input of tests/fuzz/corpus/<target>/ (the seed corpus) and
// tests/fuzz/regressions/<target>/ (inputs libFuzzer found crashing, saved by tests/fuzz/run)
// through the same entry functions the fuzzers call, built here without libFuzzer: a fixed
// crash stays fixed, and the entry functions themselves run in every test run.
#include "fuzz_entries.h"

#include <chimera/hybrid/hybrid.h>

#include <gtest/gtest.h>

#include <cstdlib>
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
TEST(FuzzRegressions, SnapshotInputs) {
  EXPECT_GT(replay("snapshot", fuzzSnapshot), 0);
}
// The committed seed (a snapshot written by snapshotSeed(); regenerate it with
// CHIMERA_WRITE_SNAPSHOT_SEED=1 after a format change, which also bumps the format's version)
// is still a snapshot this build accepts, and so is a fresh one.
TEST(FuzzRegressions, SnapshotSeedIsAccepted) {
  const std::filesystem::path file =
      std::filesystem::path(CHIMERA_FUZZ_DIR) / "corpus" / "snapshot" / "seed0.bin";
  if (std::getenv("CHIMERA_WRITE_SNAPSHOT_SEED")) {
    const std::vector<std::uint8_t> seed = snapshotSeed();
    std::filesystem::create_directories(file.parent_path());
    std::ofstream(file, std::ios::binary)
        .write(reinterpret_cast<const char*>(seed.data()), std::streamsize(seed.size()));
  }
  std::ifstream in(file, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1u);
  HybridWorld w;
  EXPECT_NO_THROW(w.restoreSnapshot(std::span<const std::uint8_t>(
      reinterpret_cast<const std::uint8_t*>(bytes.data()) + 1, bytes.size() - 1)));
  EXPECT_GT(w.bodyCount(), 0u);
  const std::vector<std::uint8_t> fresh = snapshotSeed();
  EXPECT_NO_THROW(w.restoreSnapshot(std::span<const std::uint8_t>(fresh).subspan(1)));
}

}  // namespace
}  // namespace chimera::fuzz
