// The built-in job system: a fixed set of worker threads taking chunks from a shared counter.
#include <chimera/pbd/error.h>
#include <chimera/pbd/task_system.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace chimera::pbd {

namespace {

inline void cpuRelax() {
#if defined(__SSE2__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

// Spins of a worker waiting for the next job before it sleeps (a pause is ~30-150 cycles:
// roughly 0.1 ms), and of the caller waiting for the workers inside a job before it yields its
// time slice.
constexpr int kWorkerSpins = 4000;
constexpr int kCallerSpins = 2000;

}  // namespace

// One job at a time, published as a generation in `entry` (high 32 bits; the low 31 count the
// workers inside the job, bit 31 closes it). A worker joins a job by a compare-and-swap that
// succeeds only while that generation is open, reads the job (task, count) and takes chunks from
// `next` until none is left, then leaves. The caller takes chunks too, then waits until nobody is
// inside and closes the job in one compare-and-swap: from then on no worker can join it, so the
// caller may write the next job. A worker that wakes late finds the job closed and waits for the
// next one; the caller never waits for workers that did not join (with more threads than
// cores, some never do).
struct ThreadPool::State {
  static constexpr std::uint64_t kClosed = 0x80000000ull;
  static constexpr std::uint64_t kInside = 0x7fffffffull;
  std::mutex mutex;
  std::condition_variable wake;
  std::vector<std::thread> workers;
  std::atomic<std::uint64_t> entry{kClosed};  // generation 0, closed
  std::atomic<std::uint32_t> next{0};         // the next chunk to take
  ChunkTask task;
  std::uint32_t count = 0;
  bool stop = false;
  int threads = 1;

  void work() {
    for (std::uint32_t c = next.fetch_add(1, std::memory_order_relaxed); c < count;
         c = next.fetch_add(1, std::memory_order_relaxed))
      task(c);
  }

  void workerLoop() {
    std::uint64_t seen = 0;  // the last generation this worker joined or found closed
    for (;;) {
      std::uint64_t e = entry.load(std::memory_order_acquire);
      for (int spin = 0; (e >> 32) == seen && spin < kWorkerSpins; ++spin) {
        cpuRelax();
        e = entry.load(std::memory_order_acquire);
      }
      if ((e >> 32) == seen) {
        std::unique_lock<std::mutex> lock(mutex);
        wake.wait(lock,
                  [&] { return stop || (entry.load(std::memory_order_acquire) >> 32) != seen; });
        if (stop) return;
        continue;
      }
      if (e & kClosed) {
        seen = e >> 32;
        continue;
      }
      if (!entry.compare_exchange_weak(e, e + 1, std::memory_order_acq_rel,
                                       std::memory_order_acquire))
        continue;
      seen = e >> 32;
      work();
      entry.fetch_sub(1, std::memory_order_release);
    }
  }
};

ThreadPool::ThreadPool(int threads) : state_(std::make_unique<State>()) {
  if (threads < 1 || threads > 256)
    throw Error("ThreadPool threads must be in [1, 256], got " + std::to_string(threads));
  state_->threads = threads;
  state_->workers.reserve(static_cast<std::size_t>(threads - 1));
  for (int k = 1; k < threads; ++k)
    state_->workers.emplace_back([s = state_.get()] { s->workerLoop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->stop = true;
  }
  state_->wake.notify_all();
  for (std::thread& t : state_->workers) t.join();
}

int ThreadPool::threads() const {
  return state_->threads;
}

void ThreadPool::run(std::uint32_t count, ChunkTask task) {
  State& s = *state_;
  if (count == 0) return;
  if (s.workers.empty() || count == 1) {
    for (std::uint32_t c = 0; c < count; ++c) task(c);
    return;
  }
  // Nobody is inside the last job (it is closed): the job may be rewritten.
  s.task = task;
  s.count = count;
  s.next.store(0, std::memory_order_relaxed);
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    const std::uint64_t generation = (s.entry.load(std::memory_order_relaxed) >> 32) + 1;
    s.entry.store(generation << 32, std::memory_order_release);
  }
  s.wake.notify_all();
  s.work();
  // Every chunk is taken; wait for the workers inside to finish theirs, then close.
  for (int spin = 0;; ++spin) {
    std::uint64_t e = s.entry.load(std::memory_order_acquire);
    if ((e & State::kInside) == 0 &&
        s.entry.compare_exchange_weak(e, e | State::kClosed, std::memory_order_acq_rel,
                                      std::memory_order_acquire))
      break;
    if (spin < kCallerSpins)
      cpuRelax();
    else
      std::this_thread::yield();
  }
}

}  // namespace chimera::pbd
