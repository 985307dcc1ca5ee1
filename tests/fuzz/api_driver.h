#pragma once
// Property-based driving of HybridWorld's public API: a source of decisions (a seeded generator
// for the test run, the fuzzer's bytes for libFuzzer) picks a sequence of calls, valid and
// invalid, and after each call the driver checks the world's promises:
//   - no crash, and no NaN or infinity in any query of any live body or rope;
//   - a call that throws chimera::Error leaves stateHash() and the body table unchanged, and
//     no other exception type ever escapes;
//   - ids of destroyed bodies (and forged generations) are refused by every call taking one;
//   - the world's live bodies are exactly those created, minus those destroyed and fractured,
//     plus the fragments the fracture events name;
//   - every switch and fracture event conserves linear and angular momentum within the
//     conversion bounds (the event carries the bridge's figures).
// A broken promise throws PropertyViolation carrying the call log. Replaying the same decisions
// must give the same final stateHash() (checked by the callers).
#include <chimera/hybrid/hybrid.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace chimera::fuzz {

/// Where the driver's decisions come from.
class DecisionSource {
 public:
  virtual ~DecisionSource() = default;
  /// True when it has nothing more to give (the sequence ends).
  virtual bool exhausted() const = 0;
  /// 16 bits of decision (0 once exhausted).
  virtual std::uint32_t bits() = 0;

  /// In [0, n) (0 for n == 0).
  std::uint32_t below(std::uint32_t n) { return n ? bits() % n : 0; }
  /// In [lo, hi].
  float uniform(float lo, float hi) { return lo + (hi - lo) * float(bits()) / 65535.0f; }
  /// True with probability percent / 100.
  bool chance(std::uint32_t percent) { return below(100) < percent; }
};

/// SplitMix64 from a seed: the deterministic generator of the property tests.
class SeededSource final : public DecisionSource {
 public:
  explicit SeededSource(std::uint64_t seed) : state_(seed) {}
  bool exhausted() const override { return false; }
  std::uint32_t bits() override;

 private:
  std::uint64_t state_;
};

/// The fuzzer's bytes, two per decision.
class ByteSource final : public DecisionSource {
 public:
  ByteSource(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool exhausted() const override { return pos_ >= size_; }
  std::uint32_t bits() override;

 private:
  const std::uint8_t* data_;
  std::size_t size_, pos_ = 0;
};

/// A promise of the world broken; what() holds the reason and the calls that led to it.
class PropertyViolation : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

/// What a sequence did.
struct SequenceResult {
  std::uint64_t finalHash = 0;
  int calls = 0, rejected = 0, steps = 0, switches = 0, fractures = 0, staleRefused = 0,
      created = 0;
};

/// Cluster templates shared by the sequences of one test. Sampling a template costs 20-200 ms
/// at the drivers' coarse particles (bridge::buildClusterTemplate), ten times a whole sequence's
/// physics; with a cache the driver draws each body's shape, mass, cluster settings and
/// material from kKinds fixed kinds, lets createBody sample the first body of each kind and
/// passes that template (BodyDef::clusterTemplate) to the later ones, in any sequence.
struct TemplateCache {
  static constexpr std::uint32_t kKinds = 64;
  /// Per kind: the template createBody sampled for its first body (null until then).
  std::shared_ptr<const bridge::ClusterTemplate> templates[kKinds];
};

/// Runs up to `maxCalls` calls (fewer when the source runs out) on a fresh small world.
/// `check`: verify the properties after every call (false: only make the calls, for replays).
/// `cache`: null, every body samples its own kind (the fuzzer); else the catalogue above.
/// Throws PropertyViolation.
SequenceResult runApiSequence(DecisionSource& source, int maxCalls, bool check,
                              TemplateCache* cache = nullptr);

}  // namespace chimera::fuzz
