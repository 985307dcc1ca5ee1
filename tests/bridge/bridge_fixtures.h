#pragma once
// Shared shapes, bodies and measures for the bridge tests.

#include <chimera/bridge/bridge.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace chimera::bridge::test {

/// Deterministic uniform numbers: std::mt19937 is specified bit-exactly by the standard, but
/// std::uniform_real_distribution is not, so we map the raw 32 bits ourselves.
class Rng {
 public:
  explicit Rng(std::uint32_t seed) : gen_(seed) {}
  double uniform() { return double(gen_() >> 8) * (1.0 / 16777216.0); }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  Vec3 vec(double lo, double hi) {
    const double x = uniform(lo, hi), y = uniform(lo, hi), z = uniform(lo, hi);
    return Vec3(float(x), float(y), float(z));
  }
  Quat rotation() {  // uniform on SO(3) (Shoemake)
    const double u1 = uniform(), u2 = 2 * M_PI * uniform(), u3 = 2 * M_PI * uniform();
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    return Quat(float(a * std::sin(u2)), float(a * std::cos(u2)), float(b * std::sin(u3)),
                float(b * std::cos(u3)))
        .normalized();
  }
  std::uint32_t below(std::uint32_t n) { return gen_() % n; }

 private:
  std::mt19937 gen_;
};

struct NamedShape {
  std::string name;
  ShapeDesc shape;
};

/// A closed, outward-oriented box mesh of half extents h (12 triangles).
inline ShapeDesc boxMesh(const Vec3& h) {
  std::vector<Vec3> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  std::vector<std::array<std::uint32_t, 3>> t = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6},
                                                 {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3},
                                                 {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return ShapeDesc::triangleMesh(std::move(v), std::move(t));
}

/// An irregular convex hull: a squashed, skewed octahedron plus a few extra points.
inline ShapeDesc irregularHull() {
  return ShapeDesc::convexHull({{0.6f, 0.05f, 0.0f},
                                {-0.5f, 0.0f, 0.1f},
                                {0.0f, 0.4f, 0.0f},
                                {0.1f, -0.35f, 0.0f},
                                {0.0f, 0.0f, 0.3f},
                                {0.05f, 0.1f, -0.25f},
                                {0.3f, 0.2f, 0.15f},
                                {-0.2f, -0.2f, -0.1f}},
                               0.04f);
}

/// A compound of a box, a sphere and a rotated capsule; its centre of mass (the origin, as
/// Bullet assumes) is not its centroid.
inline ShapeDesc threePartCompound() {
  std::vector<ShapeChild> c;
  c.push_back(
      {Pose{Vec3(0.0f, 0.0f, 0.0f), Quat::Identity()}, ShapeDesc::box(Vec3(0.4f, 0.2f, 0.3f))});
  c.push_back({Pose{Vec3(0.5f, 0.3f, 0.0f), Quat::Identity()}, ShapeDesc::sphere(0.25f)});
  c.push_back({Pose{Vec3(-0.3f, 0.1f, 0.2f), Quat(Eigen::AngleAxisf(0.7f, Vec3(0, 0, 1)))},
               ShapeDesc::capsule(0.12f, 0.3f)});
  return ShapeDesc::compound(std::move(c));
}

/// One shape of every type (and the axis variants), sized around half a metre.
inline std::vector<NamedShape> everyShape() {
  return {{"Box", ShapeDesc::box(Vec3(0.5f, 0.3f, 0.2f))},
          {"ThinBox", ShapeDesc::box(Vec3(0.5f, 0.01f, 0.4f))},
          {"Sphere", ShapeDesc::sphere(0.4f)},
          {"CapsuleY", ShapeDesc::capsule(0.2f, 0.3f, 1)},
          {"CapsuleX", ShapeDesc::capsule(0.15f, 0.4f, 0)},
          {"CylinderY", ShapeDesc::cylinder(0.3f, 0.25f, 1)},
          {"CylinderZ", ShapeDesc::cylinder(0.2f, 0.5f, 2)},
          {"ConeY", ShapeDesc::cone(0.3f, 0.4f, 1)},
          {"ConeX", ShapeDesc::cone(0.25f, 0.3f, 0)},
          {"ConvexHull", irregularHull()},
          {"Compound", threePartCompound()},
          {"TriangleMesh", boxMesh(Vec3(0.4f, 0.25f, 0.3f))}};
}

inline ClusterSettings settingsFor(float radius = 0.05f,
                                   ClusterModel model = ClusterModel::ShapeMatching) {
  ClusterSettings s;
  s.particleRadius = radius;
  s.model = model;
  return s;
}

/// A moving body with Bullet's inertia for its shape.
inline RigidState movingBody(const ShapeDesc& shape, float mass) {
  RigidState s;
  s.mass = mass;
  s.inertia = bulletLocalInertia(shape, mass);
  s.position = Vec3(1.0f, 2.0f, -3.0f);
  s.orientation = Quat(Eigen::AngleAxisf(0.8f, Vec3(1, 2, 3).normalized()));
  s.linearVelocity = Vec3(0.5f, -1.0f, 2.0f);
  s.angularVelocity = Vec3(1.5f, -0.7f, 3.0f);
  return s;
}

inline double relErr(const Vec3d& a, const Vec3d& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-30);
}
inline double relErr(double a, double b) {
  return std::fabs(a - b) / std::max(std::fabs(b), 1e-30);
}
/// Relative error of two tensors in the Frobenius norm.
inline double relErr(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-30);
}

/// Particle positions and velocities of a group definition.
struct Particles {
  std::vector<Vec3> x, v;
};
inline Particles particlesOf(const pbd::GroupDef& g) {
  Particles p;
  for (const auto& d : g.particles) {
    p.x.push_back(d.position);
    p.v.push_back(d.velocity);
  }
  return p;
}

}  // namespace chimera::bridge::test
