#pragma once
// Implementation detail shared by the modules (not API): the slots behind every Handle<Tag>.
// A slot is alive or free; releasing it bumps its generation so old handles turn stale, and
// free slots are reused last-released first (deterministic). The owner keeps its records in a
// vector indexed by slot, grown when acquire() returns index == its size.

#include <chimera/pbd/error.h>
#include <chimera/pbd/handle.h>

#include <string>
#include <vector>

namespace chimera::detail {

template <class Tag>
class SlotPool {
 public:
  using Id = Handle<Tag>;

  Id acquire() {
    if (!free_.empty()) {
      const std::uint32_t i = free_.back();
      free_.pop_back();
      slots_[i].alive = true;
      return {i, slots_[i].generation};
    }
    slots_.push_back({0, true});
    return {std::uint32_t(slots_.size() - 1), 0};
  }
  // The index the next acquire() returns.
  std::uint32_t peekNext() const {
    return free_.empty() ? std::uint32_t(slots_.size()) : free_.back();
  }
  // The slot of a live handle (not checked: call require() first on user input).
  void release(std::uint32_t index) {
    slots_[index].alive = false;
    ++slots_[index].generation;
    free_.push_back(index);
  }
  bool contains(Id id) const {
    return id.index < slots_.size() && slots_[id.index].alive &&
           slots_[id.index].generation == id.generation;
  }
  // The index of a live handle; throws chimera::Error "<what> (index i, generation g) is
  // unknown or stale" otherwise.
  std::uint32_t require(Id id, const char* what) const {
    if (!contains(id))
      throw Error(std::string(what) + " (index " + std::to_string(id.index) + ", generation " +
                  std::to_string(id.generation) + ") is unknown or stale");
    return id.index;
  }
  bool alive(std::uint32_t index) const { return slots_[index].alive; }
  Id idOf(std::uint32_t index) const { return {index, slots_[index].generation}; }
  std::uint32_t generation(std::uint32_t index) const { return slots_[index].generation; }
  // Slots ever acquired (alive or free).
  std::uint32_t size() const { return std::uint32_t(slots_.size()); }
  // Heap bytes of the pool's arrays (capacities; ParticleWorld::memoryUsage).
  std::size_t memoryBytes() const {
    return slots_.capacity() * sizeof(Slot) + free_.capacity() * sizeof(std::uint32_t);
  }

  // The whole state (snapshots): per slot its generation and liveness, and the free list in
  // the order acquire() pops it (from the back).
  struct State {
    std::vector<std::uint32_t> generations;
    std::vector<std::uint8_t> alive;
    std::vector<std::uint32_t> freeList;
  };
  State state() const {
    State s;
    for (const Slot& slot : slots_) {
      s.generations.push_back(slot.generation);
      s.alive.push_back(slot.alive ? 1 : 0);
    }
    s.freeList = free_;
    return s;
  }
  // Replaces the state; throws chimera::Error naming `what` (the pool unchanged) unless the
  // free list holds every dead slot exactly once and no live one.
  void setState(const State& s, const char* what) {
    const std::size_t n = s.generations.size();
    if (s.alive.size() != n)
      throw Error(std::string(what) + ": " + std::to_string(s.alive.size()) +
                  " liveness flags for " + std::to_string(n) + " slots");
    std::vector<std::uint8_t> listed(n, 0);
    std::size_t dead = 0;
    for (std::size_t i = 0; i < n; ++i) dead += s.alive[i] ? 0 : 1;
    for (std::uint32_t i : s.freeList) {
      if (i >= n || s.alive[i] || listed[i])
        throw Error(std::string(what) + ": free list entry " + std::to_string(i) +
                    " is out of range, live or listed twice");
      listed[i] = 1;
    }
    if (s.freeList.size() != dead)
      throw Error(std::string(what) + ": free list has " + std::to_string(s.freeList.size()) +
                  " entries for " + std::to_string(dead) + " free slots");
    slots_.resize(n);
    for (std::size_t i = 0; i < n; ++i) slots_[i] = {s.generations[i], s.alive[i] != 0};
    free_ = s.freeList;
  }

 private:
  struct Slot {
    std::uint32_t generation;
    bool alive;
  };
  std::vector<Slot> slots_;
  std::vector<std::uint32_t> free_;
};

}  // namespace chimera::detail
