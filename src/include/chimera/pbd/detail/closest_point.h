#pragma once
// Implementation detail shared by the modules (not API): the closest point on a triangle, in
// the precision of the caller's vectors (float for the solver's triangle meshes, double for the
// bridge's sampling depth). Public-but-detail for the same reason as validate.h.

#include <Eigen/Core>

namespace chimera::pbd::detail {

/// Closest point to p on triangle abc (Ericson, "Real-Time Collision Detection", section
/// 5.1.5: Voronoi regions of the vertices, edges and face). V is an Eigen 3-vector.
template <class V>
V closestOnTriangle(const V& p, const V& a, const V& b, const V& c) {
  using S = typename V::Scalar;
  const S zero(0);
  const V ab = b - a, ac = c - a, ap = p - a;
  const S d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= zero && d2 <= zero) return a;
  const V bp = p - b;
  const S d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= zero && d4 <= d3) return b;
  const S vc = d1 * d4 - d3 * d2;
  if (vc <= zero && d1 >= zero && d3 <= zero) return a + (d1 / (d1 - d3)) * ab;
  const V cp = p - c;
  const S d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= zero && d5 <= d6) return c;
  const S vb = d5 * d2 - d1 * d6;
  if (vb <= zero && d2 >= zero && d6 <= zero) return a + (d2 / (d2 - d6)) * ac;
  const S va = d3 * d6 - d5 * d4;
  if (va <= zero && (d4 - d3) >= zero && (d5 - d6) >= zero)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const S denom = S(1) / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace chimera::pbd::detail
