#pragma once
/// Chimera's one error mechanism: every call that rejects its input throws chimera::Error with a
/// message naming the field and the offending value, and leaves the object it was called on
/// exactly as it was. Stepping never throws: non-finite state found during a step is quarantined
/// and reported instead (see ParticleWorld::step).

#include <stdexcept>
#include <string>

namespace chimera {

/// Thrown by every Chimera call whose input is invalid (NaN, infinities, non-positive mass or
/// size, degenerate geometry, unknown or stale handles). The world is unchanged when it is thrown.
class Error : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace chimera
