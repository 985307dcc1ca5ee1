#pragma once
/// Stateless constraint projections of the XPBD solver. Each is a pure function of positions,
/// inverse masses and the constraint's parameters, unit-testable without a world.
///
/// General rule (src/README.md "Constraint projections"; XPBD: Macklin, Mueller, Chentanez
/// 2016): for a constraint C(x) = 0 (or >= 0) with gradients grad_i C, compliance alpha and
/// sub-step h,
///   alpha~ = alpha / h^2,  dlambda = (-C - alpha~ lambda) / (sum_j w_j |grad_j C|^2 + alpha~),
///   x_i += w_i grad_i C dlambda.
/// With alpha = 0 this is the mass-weighted minimal displacement (argmin sum m_i |d_i|^2
/// subject to the linearised constraint).

#include <chimera/pbd/types.h>

#include <span>

namespace chimera::pbd {

/// Which side of a distance rest length is allowed.
enum class DistanceKind : std::uint8_t {
  Equal,   ///< |xa - xb| = L (a rod)
  AtMost,  ///< |xa - xb| <= L (a rope)
  AtLeast  ///< |xa - xb| >= L (a strut, or a contact)
};

/// Exact minimal mass-weighted displacement keeping a and b at distance L
/// (C = |xa - xb| - L, n = (xa - xb)/|xa - xb|):
///   xa -= w_a/(w_a + w_b) * C * n,  xb += w_b/(w_a + w_b) * C * n.
/// A stretched pair (C > 0) moves closer. Coincident particles have no direction: they are
/// left unchanged (deterministic fallback). Both pinned (w_a = w_b = 0): unchanged.
void projectDistanceExact(Vec3& xa, float wa, Vec3& xb, float wb, float restLength);

/// One XPBD iteration of a distance constraint. `alphaTilde` = compliance / h^2;
/// `lambda` is the constraint's accumulated multiplier this sub-step (updated).
/// Writes the position corrections to `da`, `db` (zero when inactive) and returns the
/// constraint value C before the correction. Inequality kinds project only when violated.
/// Coincident particles: no correction. Projections return corrections instead of moving the
/// particles so that the solver can add them to both the positions and the sub-step's
/// displacement: velocities then come from the intended displacements, not from differences of
/// rounded positions (which would let single-precision rounding drift the momentum).
float solveDistance(const Vec3& xa, float wa, const Vec3& xb, float wb, float restLength,
                    DistanceKind kind, float alphaTilde, float& lambda, Vec3& da, Vec3& db);

/// One XPBD iteration of a general constraint given its value `c` and gradients `grad`
/// (one per particle, inverse masses `w`). With `inequality`, acts only while c < 0.
/// Returns dlambda (0 when nothing moves, or when the gradients vanish); the correction of
/// particle i is w[i] * dlambda * grad[i].
float solveGeneral(std::span<const float> w, float c, std::span<const Vec3> grad, bool inequality,
                   float alphaTilde, float& lambda);

/// Signed volume of the tetrahedron (x0, x1, x2, x3): (x1-x0) x (x2-x0) . (x3-x0) / 6.
float tetraVolume(const Vec3& x0, const Vec3& x1, const Vec3& x2, const Vec3& x3);

/// One XPBD iteration of the tetrahedral volume constraint C = V(x) - V0; writes the four
/// corrections to `corr` and returns C before the correction. Degenerate gradients (all
/// particles collinear or coincident): zero corrections.
float solveVolume(const Vec3 x[4], const float w[4], float restVolume, float alphaTilde,
                  float& lambda, Vec3 corr[4]);

/// Robust rotation extraction (Mueller, Bender, Chentanez, Macklin, MIG 2016): refines `q`
/// (warm start, updated in place, kept normalised) toward the rotation part of A in at most
/// `maxIterations` iterations. Survives degenerate and inverted A (coplanar, collinear or
/// collapsed clusters). Returns the iterations used.
int extractRotation(const Mat3& a, Quat& q, int maxIterations = 20);

}  // namespace chimera::pbd
