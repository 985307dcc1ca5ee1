#pragma once
/// Deterministic parallel loops for the particle world (src/README.md, "Threads").
///
/// `parallelFor` cuts an index range into chunks of a fixed `grain`: where the chunks begin and
/// end depends only on the range and the grain, never on how many threads run them, and the
/// world only hands it loops whose chunks write disjoint data (or their own output, merged in
/// chunk order afterwards). So a step gives the same bits with 1, 2 or 8 threads, on the
/// built-in `ThreadPool` or on a game's own `JobSystem`.

#include <algorithm>
#include <cstdint>
#include <memory>

namespace chimera::pbd {

/// A non-owning reference to the work of one parallel loop: `call(context, chunk)` runs chunk
/// `chunk`. Trivially copyable; creating one allocates nothing.
struct ChunkTask {
  void (*call)(const void* context, std::uint32_t chunk) = nullptr;
  const void* context = nullptr;
  void operator()(std::uint32_t chunk) const { call(context, chunk); }
};

/// A job system the particle world runs its parallel loops on: the built-in ThreadPool, or a
/// game's own (ParticleWorld::setJobSystem). Contract of run(count, task): call task(c)
/// exactly once for every c in [0, count), on any threads and in any order, and return only
/// after every call has returned (its writes visible to the caller). The world calls run from
/// one thread at a time and never re-entrantly; task never throws and never blocks on another
/// chunk, so running the chunks one after the other on the calling thread is a valid
/// implementation.
class JobSystem {
 public:
  virtual ~JobSystem() = default;
  /// Runs task(0) ... task(count - 1) and waits for all of them (count >= 1).
  virtual void run(std::uint32_t count, ChunkTask task) = 0;
};

/// The built-in pool: `threads - 1` worker threads created once by the constructor (the
/// calling thread is the other one), joined by the destructor. run() allocates nothing. Workers
/// take chunks from a shared counter; after a job they spin briefly (about 0.1 ms) for the next
/// one before they sleep, so the short phases of a sub-step do not pay a wake-up each.
class ThreadPool final : public JobSystem {
 public:
  /// threads >= 1 (1: no worker, run() calls the chunks in order on the caller).
  explicit ThreadPool(int threads);
  ~ThreadPool() override;
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  void run(std::uint32_t count, ChunkTask task) override;
  /// The thread count it was built with (workers + the caller).
  int threads() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// Runs fn(b, e) for every chunk [b, e) of [begin, end) cut every `grain` indices from `begin`
/// (the last chunk shorter), on `jobs` when it is non-null and there is more than one chunk,
/// else in order on the calling thread. The chunks do not depend on the job system or its
/// thread count; fn must only write what its own chunk owns. Allocates nothing.
template <class Fn>
void parallelFor(JobSystem* jobs, std::uint32_t begin, std::uint32_t end, std::uint32_t grain,
                 const Fn& fn) {
  if (end <= begin) return;
  grain = std::max<std::uint32_t>(grain, 1u);
  const std::uint32_t span = end - begin;
  const std::uint32_t chunks = span / grain + (span % grain != 0 ? 1u : 0u);
  if (jobs == nullptr || chunks == 1) {
    for (std::uint32_t b = begin; b < end; b += std::min(grain, end - b))
      fn(b, b + std::min(grain, end - b));
    return;
  }
  struct Context {
    const Fn* fn;
    std::uint32_t begin, end, grain;
  } context{&fn, begin, end, grain};
  jobs->run(chunks, ChunkTask{[](const void* c, std::uint32_t chunk) {
                                const Context& k = *static_cast<const Context*>(c);
                                const std::uint32_t b = k.begin + chunk * k.grain;
                                (*k.fn)(b, b + std::min(k.grain, k.end - b));
                              },
                              &context});
}

}  // namespace chimera::pbd
