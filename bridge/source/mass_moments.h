#pragma once
// Private helpers of the bridge: the mass moments of point sets, in double precision (float sums of
// ~1e5 terms lose the 1e-6 we promise).

#include <chimera/bridge/conversion.h>
#include <chimera/bridge/rigid_state.h>
#include <chimera/pbd/detail/validate.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <span>

namespace chimera::bridge::detail {

using Mat3d = Eigen::Matrix3d;

// The shared input checks (chimera/pbd/detail/validate.h).
using chimera::detail::fail;
using chimera::detail::finite;
using chimera::detail::str;

/// Inertia of a point set about the origin: sum m (|r|^2 Id - r r^T).
inline Mat3d pointInertia(std::span<const Vec3> r, std::span<const float> m) {
  Mat3d s = Mat3d::Zero();
  for (std::size_t i = 0; i < r.size(); ++i) {
    const Vec3d ri = r[i].cast<double>();
    s += double(m[i]) * ri * ri.transpose();
  }
  return s.trace() * Mat3d::Identity() - s;
}

/// Principal frame of a symmetric inertia: I = U diag(d) U^T with det U = +1.
struct Principal {
  Mat3d axes;
  Vec3d moments;
};
inline Principal principal(const Mat3d& inertia) {
  Eigen::SelfAdjointEigenSolver<Mat3d> es(inertia);
  Principal p{es.eigenvectors(), es.eigenvalues()};
  if (p.axes.determinant() < 0) p.axes.col(2) = -p.axes.col(2);
  return p;
}

/// Mass, centre of mass, linear momentum, angular momentum about the centre and kinetic energy
/// of particles (double precision).
struct ParticleSums {
  double mass = 0;
  Vec3d com = Vec3d::Zero();
  Vec3d momentum = Vec3d::Zero();
  Vec3d angularMomentum = Vec3d::Zero();
  double kineticEnergy = 0;
};
inline ParticleSums particleSums(std::span<const Vec3> x, std::span<const Vec3> v,
                                 std::span<const float> m) {
  ParticleSums s;
  Vec3d mx = Vec3d::Zero();
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double mi = m[i];
    const Vec3d vi = v[i].cast<double>();
    s.mass += mi;
    mx += mi * x[i].cast<double>();
    s.momentum += mi * vi;
    s.kineticEnergy += 0.5 * mi * vi.squaredNorm();
  }
  s.com = mx / s.mass;
  const Vec3d vc = s.momentum / s.mass;
  for (std::size_t i = 0; i < x.size(); ++i)
    s.angularMomentum +=
        double(m[i]) * (x[i].cast<double>() - s.com).cross(v[i].cast<double>() - vc);
  return s;
}

// Fills the momentum and energy sides of a particles -> rigid report: before from the
// particles' sums, after from the rigid result.
inline void fillReport(ConversionReport& rep, const ParticleSums& before, const RigidState& s) {
  rep.linearMomentumBefore = before.momentum;
  rep.angularMomentumBefore = before.angularMomentum;
  rep.kineticEnergyBefore = before.kineticEnergy;
  rep.linearMomentumAfter = s.linearMomentum();
  rep.angularMomentumAfter = s.angularMomentum();
  rep.kineticEnergyAfter = s.kineticEnergy();
  rep.deformationEnergy = rep.kineticEnergyBefore - rep.kineticEnergyAfter;
  rep.energyGained = rep.kineticEnergyAfter > rep.kineticEnergyBefore * (1.0 + 1e-6) + 1e-12;
}

}  // namespace chimera::bridge::detail
