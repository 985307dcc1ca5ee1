#pragma once
// Scenes and measurements shared by the hybrid tests: a fixture that reads like the physics.

#include <chimera/hybrid/hybrid.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace chimera::test {

/// A box body definition: half extents `half`, mass `m`, centre of mass at `at`.
inline BodyDef boxDef(const Vec3& half, float m, const Vec3& at,
                      Representation rep = Representation::Rigid) {
  BodyDef d;
  d.shape = bridge::ShapeDesc::box(half);
  d.mass = m;
  d.pose.position = at;
  d.representation = rep;
  return d;
}

/// A breakable slab in particles (distance network, links break at 2 % strain, fracture policy
/// on): half extents 0.3 x 0.3 x 0.1 m, mass `m`, at `at`.
inline BodyDef breakableSlab(float m, const Vec3& at) {
  BodyDef d = boxDef(Vec3(0.3f, 0.3f, 0.1f), m, at, Representation::Particles);
  d.cluster.model = bridge::ClusterModel::DistanceNetwork;
  d.cluster.breakable = true;
  d.cluster.breakStrain = 0.02f;
  d.policies.fracture.enabled = true;
  return d;
}

/// Steps the world n times.
inline void simulate(HybridWorld& w, int n) {
  for (int i = 0; i < n; ++i) w.step();
}

/// Largest particle speed of a particle body (0 for a rigid one).
inline float maxParticleSpeed(const HybridWorld& w, BodyId id) {
  const pbd::GroupHandle g = w.particleGroup(id);
  if (!g.isSet()) return 0.0f;
  float s = 0.0f;
  for (const Vec3& v : w.particleWorld().velocities(g)) s = std::max(s, v.norm());
  return s;
}

/// Total linear momentum of all bodies, kg m/s (double).
inline Eigen::Vector3d totalMomentum(const HybridWorld& w) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (BodyId id : w.bodies()) p += w.linearMomentum(id).cast<double>();
  return p;
}

/// Total angular momentum of all bodies about the world origin, kg m^2/s (double).
inline Eigen::Vector3d totalAngularMomentum(const HybridWorld& w) {
  Eigen::Vector3d l = Eigen::Vector3d::Zero();
  for (BodyId id : w.bodies())
    l += w.angularMomentum(id).cast<double>() +
         w.centerOfMass(id).cast<double>().cross(w.linearMomentum(id).cast<double>());
  return l;
}

}  // namespace chimera::test
