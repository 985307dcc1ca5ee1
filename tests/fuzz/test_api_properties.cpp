// Property-based fuzzing of HybridWorld's public API (api_driver.h): seeded random sequences
// of valid and invalid calls, every property checked after every call, each sequence replayed
// to the same stateHash. Sharded so ctest -j runs shards in parallel; CHIMERA_FUZZ_LONG=1 runs
// ten times as many sequences.
#include "api_driver.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace chimera::fuzz {
namespace {

// g++ defines __SANITIZE_ADDRESS__ under -fsanitize=address; clang++ answers
// __has_feature(address_sanitizer) instead (tests/run --sanitize builds with clang++).
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CHIMERA_CLANG_ASAN 1
#endif
#endif
#ifndef CHIMERA_CLANG_ASAN
#define CHIMERA_CLANG_ASAN 0
#endif

constexpr int kShards = 8;
constexpr int kSequencesPerShard = 250;  // 2,000 in the normal run
constexpr int kCallsPerSequence = 200;

int sequencesPerShard() {
  const char* longRun = std::getenv("CHIMERA_FUZZ_LONG");
  if (longRun && std::string(longRun) == "1") return 10 * kSequencesPerShard;
#if defined(__SANITIZE_ADDRESS__) || CHIMERA_CLANG_ASAN
  // Under ASan + UBSan (tests/run --sanitize) half of the sequences, 1,000: a shard of 250 costs
  // ~78 s CPU there (20 times the normal build), and the sanitizers look for memory and UB
  // errors, which 1,000 sequences of every call exercise; the normal run keeps all 2,000.
  return kSequencesPerShard / 2;
#else
  return kSequencesPerShard;
#endif
}

// Seeds whose sequences broke a promise before the speed limits of applyImpulse, applyForce
// and setVelocity (tests/fuzz/README.md, "Bugs found"; test_found_bugs.cpp has each reduced to
// its physics). The shards run them as any other seed; this test replays them by name.
constexpr std::uint64_t kFormerlyFailingSeeds[] = {
    4000036,  // kineticEnergy of a body not finite after applyImpulse (call 130)
    5000101,  // a free-flight switch to particles missed momentum by 0.5 % (|dp| 0.076 of 13.8)
};

TEST(ApiPropertiesFound, FormerlyFailingSeedsKeepEveryPromise) {
  for (std::uint64_t seed : kFormerlyFailingSeeds) {
    SeededSource source(seed);
    try {
      runApiSequence(source, kCallsPerSequence, true);
    } catch (const PropertyViolation& e) {
      ADD_FAILURE() << "seed " << seed << ": " << e.what();
    }
  }
}

class ApiProperties : public testing::TestWithParam<int> {};

TEST_P(ApiProperties, RandomCallSequencesKeepEveryPromise) {
  const auto start = std::chrono::steady_clock::now();
  SequenceResult total;
  TemplateCache cache;
  const int n = sequencesPerShard();
  struct Replay {
    std::uint64_t seed, hash;
  };
  std::vector<Replay> replays;
  for (int i = 0; i < n; ++i) {
    const std::uint64_t seed = std::uint64_t(GetParam()) * 1000003u + std::uint64_t(i);
    SeededSource first(seed);
    SequenceResult r;
    try {
      r = runApiSequence(first, kCallsPerSequence, true, &cache);
    } catch (const PropertyViolation& e) {
      ADD_FAILURE() << "seed " << seed << ": " << e.what();
      continue;
    }
    ASSERT_EQ(r.calls, kCallsPerSequence);
    replays.push_back({seed, r.finalHash});
    total.rejected += r.rejected;
    total.steps += r.steps;
    total.switches += r.switches;
    total.fractures += r.fractures;
    total.staleRefused += r.staleRefused;
    total.created += r.created;
  }
  // Every sequence replayed, after all of the shard's first runs: the same calls in a process
  // whose heap and template cache have been through all the other sequences since must give
  // the same state (a first run may have sampled a kind's template that its replay is given).
  for (const Replay& p : replays) {
    SeededSource again(p.seed);
    const SequenceResult replay = runApiSequence(again, kCallsPerSequence, false, &cache);
    ASSERT_EQ(replay.finalHash, p.hash) << "seed " << p.seed << ": replay differs";
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "shard %d: %d sequences x %d calls, each replayed, in %.1f s: %d bodies created, %d steps, "
      "%d refused calls (%d with stale ids), %d switches, %d fractures\n",
      GetParam(), n, kCallsPerSequence, s, total.created, total.steps, total.rejected,
      total.staleRefused, total.switches, total.fractures);
  // The sequences exercise what they are meant to: refusals, switches and steps happen.
  EXPECT_GT(total.rejected, n);
  EXPECT_GT(total.switches, n / 4);
  EXPECT_GT(total.steps, n * 20);
}

INSTANTIATE_TEST_SUITE_P(Shards, ApiProperties, testing::Range(0, kShards));

}  // namespace
}  // namespace chimera::fuzz
