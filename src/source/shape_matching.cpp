// Shape matching, and the body state of rigid clusters (centre, inertia, momenta).
#include <Eigen/Eigenvalues>
#include <algorithm>

#include "world_state.h"

namespace chimera::pbd {

namespace detail {

Mat3 safeInverseInertia(const Mat3& inertia, Mat3* axes, Vec3* principal) {
  Eigen::SelfAdjointEigenSolver<Mat3> eig(inertia);
  const Vec3& ev = eig.eigenvalues();
  const float cutoff = std::max(ev.maxCoeff(), 0.0f) * 1e-6f;
  Vec3 inv = Vec3::Zero();
  for (int k = 0; k < 3; ++k) inv[k] = ev[k] > cutoff && ev[k] > 0.0f ? 1.0f / ev[k] : 0.0f;
  if (axes) *axes = eig.eigenvectors();
  if (principal)
    for (int k = 0; k < 3; ++k) (*principal)[k] = inv[k] > 0.0f ? ev[k] : 0.0f;
  return eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
}

// The rotation of a free rigid body over h, by the symmetric splitting of its kinetic energy
// H = sum_k (a_k . L)^2 / (2 I_k) into its three principal terms (Dullweber, Leimkuhler and
// McLachlan, J. Chem. Phys. 107, 1997): each term's flow is an exact rotation about its own
// principal axis a_k by h (a_k . L) / I_k, which keeps a_k and L; composed as
// 1(h/2) 2(h/2) 3(h) 2(h/2) 1(h/2). L is kept exactly and the energy error stays bounded
// (no drift), where a rotation by I^-1 L h (explicit in the gyroscopic term) drifts toward the
// axis of least inertia. Axes without inertia (a collinear cluster's) do not turn.
Mat3 freeRotation(const Mat3& axes, const Vec3& principal, const Vec3& angularMomentum, float h) {
  Mat3 a = axes, q = Mat3::Identity();
  auto flow = [&](int k, float tau) {
    if (principal[k] <= 0.0f) return;
    const float angle = tau * a.col(k).dot(angularMomentum) / principal[k];
    if (angle == 0.0f) return;
    const Mat3 r(Eigen::AngleAxisf(angle, a.col(k).normalized()));
    a = r * a;
    q = r * q;
  };
  flow(0, 0.5f * h);
  flow(1, 0.5f * h);
  flow(2, h);
  flow(1, 0.5f * h);
  flow(0, 0.5f * h);
  return q;
}

}  // namespace detail

using detail::safeInverseInertia;

void ParticleWorld::Impl::measureBody(std::uint32_t k) {
  const ShapeC& s = shapes[k];
  RigidBodyState& b = bodies[k];
  const Vec3 origin = x[shapeIdx[s.members.first]];  // small offsets: less rounding
  Vec3 c = Vec3::Zero();
  for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
    const std::uint32_t i = shapeIdx[j];
    if (rigidOf[i] == k) c += mass[i] * (x[i] - origin);
  }
  b.c = origin + c / b.mass;
  b.inertia = Mat3::Zero();
  for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
    const std::uint32_t i = shapeIdx[j];
    if (rigidOf[i] != k) continue;
    const Vec3 r = x[i] - b.c;
    b.inertia += mass[i] * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
  }
  b.invInertia = safeInverseInertia(b.inertia, &b.axes, &b.principal);
  if (!b.tracked) {
    b.momentum = Vec3::Zero();
    b.angularMomentum = Vec3::Zero();
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] != k) continue;
      b.momentum += mass[i] * v[i];
      b.angularMomentum += mass[i] * (x[i] - b.c).cross(v[i]);
    }
    b.tracked = true;
  }
}

bool ParticleWorld::Impl::isLiveBody(std::uint32_t k) const {
  return shapes[k].rigid && !groups[owner[shapeIdx[shapes[k].members.first]]].quarantined;
}

// Shape matching (Mueller et al. 2005): goal g_i = c + R q_i, R the rotation part of
// A = sum m_i p_i q_i^T by warm-started robust extraction. In exact arithmetic the move
// d_i = k (g_i - x_i) changes neither the centroid nor the angular momentum. In single
// precision the centroid's rounding would shift every particle alike, a systematic drift of
// momentum (about 1e-4 relative per step), so the residual net translation and rotation of the
// d_i are removed explicitly: both are then conserved to rounding of the small d_i themselves.
// Groups own disjoint particles and shapes, so groups run in parallel (chunks of kShapeGrain
// groups, fixed: src/README.md, "Threads"); the shapes of one group, which may share
// particles, run in order.
void ParticleWorld::Impl::solveShapes() {
  constexpr std::uint32_t kShapeGrain = 16;
  if (shapes.empty()) return;
  parallelFor(0, static_cast<std::uint32_t>(groups.size()), kShapeGrain,
              [this](std::uint32_t gb, std::uint32_t ge) {
                for (std::uint32_t gi = gb; gi < ge; ++gi)
                  for (std::uint32_t k = groups[gi].shapes.first; k < groups[gi].shapes.end(); ++k)
                    solveShape(shapes[k]);
              });
}

void ParticleWorld::Impl::solveShape(ShapeC& s) {
  {
    const std::uint32_t b = s.members.first, e = s.members.end();
    const Vec3 origin = x[shapeIdx[b]];  // offsets from a member keep the sums small
    Vec3 c = Vec3::Zero();
    for (std::uint32_t k = b; k < e; ++k) c += mass[shapeIdx[k]] * (x[shapeIdx[k]] - origin);
    c /= s.mass;
    Mat3 a = Mat3::Zero();
    for (std::uint32_t k = b; k < e; ++k)
      a += (mass[shapeIdx[k]] * (x[shapeIdx[k]] - origin - c)) * shapeRest[k].transpose();
    extractRotation(a, s.q, 20);
    const Mat3 r = s.q.toRotationMatrix();
    Vec3 meanMove = Vec3::Zero(), torque = Vec3::Zero();
    Mat3 inertia = Mat3::Zero();
    for (std::uint32_t k = b; k < e; ++k) {
      const std::uint32_t i = shapeIdx[k];
      const Vec3 p = x[i] - origin - c;
      const Vec3 d = s.stiffness * (r * shapeRest[k] - p);
      meanMove += mass[i] * d;
      torque += mass[i] * p.cross(d);
      inertia += mass[i] * (p.squaredNorm() * Mat3::Identity() - p * p.transpose());
    }
    meanMove /= s.mass;
    const Vec3 spin = safeInverseInertia(inertia) * torque;
    const std::uint32_t self = static_cast<std::uint32_t>(&s - shapes.data());
    for (std::uint32_t k = b; k < e; ++k) {
      const std::uint32_t i = shapeIdx[k];
      if (w[i] <= 0.0f) continue;
      const Vec3 p = x[i] - origin - c;
      const Vec3 d = s.stiffness * (r * shapeRest[k] - p);
      // A rigid body's own shape matching exerts no net impulse on it: its (rounding-level)
      // displacement stays out of the corrections the velocity pass turns into impulses.
      if (rigidOf[i] == self)
        x[i] += d - meanMove - spin.cross(p);
      else
        move(i, d - meanMove - spin.cross(p));
    }
  }
}

}  // namespace chimera::pbd
