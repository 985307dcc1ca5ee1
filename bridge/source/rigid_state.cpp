// Momentum, energy and validation of the neutral rigid state.
#include <chimera/bridge/rigid_state.h>

#include "mass_moments.h"

namespace chimera::bridge {

Eigen::Matrix3d RigidState::worldInertia() const {
  const Eigen::Matrix3d r = orientation.cast<double>().normalized().toRotationMatrix();
  return r * inertia.cast<double>().asDiagonal() * r.transpose();
}

Vec3d RigidState::linearMomentum() const {
  return double(mass) * linearVelocity.cast<double>();
}

Vec3d RigidState::angularMomentum() const {
  return worldInertia() * angularVelocity.cast<double>();
}

double RigidState::kineticEnergy() const {
  const Vec3d w = angularVelocity.cast<double>();
  return 0.5 * double(mass) * linearVelocity.cast<double>().squaredNorm() +
         0.5 * w.dot(worldInertia() * w);
}

void validate(const MassProperties& m, const char* what) {
  using detail::fail;
  if (!(std::isfinite(m.mass) && m.mass > 0.0f))
    fail(what, ".mass must be finite and > 0, got ", m.mass);
  for (int k = 0; k < 3; ++k)
    if (!(std::isfinite(m.inertia[k]) && m.inertia[k] > 0.0f))
      fail(what, ".inertia[", k, "] must be finite and > 0, got ", m.inertia[k], " (inertia ",
           detail::str(m.inertia), ")");
  // A real mass distribution has I_a <= I_b + I_c for every permutation.
  const double ix = m.inertia.x(), iy = m.inertia.y(), iz = m.inertia.z();
  const double tol = 1e-5 * (ix + iy + iz);
  if (ix > iy + iz + tol || iy > ix + iz + tol || iz > ix + iy + tol)
    fail(what, ".inertia ", detail::str(m.inertia),
         " violates the triangle inequality (no mass distribution has it)");
}

void validate(const RigidState& s) {
  using detail::fail;
  validate(s.massProperties(), "RigidState");
  if (!s.position.allFinite())
    fail("RigidState.position must be finite, got ", detail::str(s.position));
  if (!s.orientation.coeffs().allFinite() || std::fabs(s.orientation.norm() - 1.0f) > 1e-3f)
    fail("RigidState.orientation must be a finite unit quaternion, got norm ",
         s.orientation.norm());
  if (!s.linearVelocity.allFinite())
    fail("RigidState.linearVelocity must be finite, got ", detail::str(s.linearVelocity));
  if (!s.angularVelocity.allFinite())
    fail("RigidState.angularVelocity must be finite, got ", detail::str(s.angularVelocity));
}

}  // namespace chimera::bridge
