// Constraint graph: greedy colouring of each group's distance constraints into sweep order.
#include <bit>

#include "world_state.h"

namespace chimera::pbd::detail {

// Greedy colouring of a group's distance constraints (in definition order, so deterministic):
// each constraint takes the lowest colour not used by a constraint already sharing one of its
// particles. Returns the sweep order: colour by colour, definition order within a colour.
// Sweeping colour by colour instead of particle by particle matters twice: a particle-ordered
// Gauss-Seidel sweep of one iteration per sub-step is unstable on stiff 3D lattices (its
// consecutive projections of one particle's links amplify under sub-stepping), and
// consecutive constraints of one colour share no particle, so their projections do not wait on
// each other.
std::vector<std::uint32_t> colourOrder(const std::vector<DistanceDef>& defs, std::size_t n,
                                       std::vector<std::uint8_t>& colour) {
  std::vector<std::uint64_t> used(n, 0);
  colour.assign(defs.size(), 0);
  std::uint32_t count[65] = {};
  for (std::size_t k = 0; k < defs.size(); ++k) {
    const std::uint64_t busy = used[defs[k].a] | used[defs[k].b];
    const int c = busy == ~std::uint64_t{0} ? 64 : std::countr_one(busy);
    if (c < 64) {
      used[defs[k].a] |= std::uint64_t{1} << c;
      used[defs[k].b] |= std::uint64_t{1} << c;
    }
    colour[k] = static_cast<std::uint8_t>(c);
    ++count[c];
  }
  std::uint32_t start[65];
  std::uint32_t sum = 0;
  for (int c = 0; c < 65; ++c) {
    start[c] = sum;
    sum += count[c];
  }
  std::vector<std::uint32_t> order(defs.size());
  for (std::size_t k = 0; k < defs.size(); ++k)
    order[start[colour[k]]++] = static_cast<std::uint32_t>(k);
  return order;
}

}  // namespace chimera::pbd::detail
