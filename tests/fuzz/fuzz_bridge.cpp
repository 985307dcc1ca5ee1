// fuzzBridge (fuzz_entries.h): random shapes and mass properties through the bridge. A
// template must reproduce the body's mass properties, and rigid -> cluster -> rigid must give
// the body back (the bridge's promises in cluster_template.h and conversion.h).
#include "fuzz_entries.h"

#include "api_driver.h"

#include <chimera/bridge/bridge.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace chimera::fuzz {
namespace {

using bridge::ShapeDesc;
using pbd::Vec3;

// A dimension: mostly in [0.05, 1] m, sometimes zero, negative or not finite.
float dimension(DecisionSource& s) {
  switch (s.below(40)) {
    case 0:
      return 0.0f;
    case 1:
      return -0.1f;
    case 2:
      return std::numeric_limits<float>::quiet_NaN();
    case 3:
      return std::numeric_limits<float>::infinity();
    default:
      return s.uniform(0.05f, 1.0f);
  }
}

Vec3 point(DecisionSource& s, float r) {
  return Vec3(s.uniform(-r, r), s.uniform(-r, r), s.uniform(-r, r));
}

ShapeDesc convexShape(DecisionSource& s, int depth);

ShapeDesc shape(DecisionSource& s, int depth = 0) {
  const int axis = int(s.below(4));       // 3: invalid
  switch (depth > 2 ? 1u : s.below(8)) {  // nesting is bounded: deeper shapes are spheres
    case 0:
      return ShapeDesc::box(Vec3(dimension(s), dimension(s), dimension(s)));
    case 1:
      return ShapeDesc::sphere(dimension(s));
    case 2:
      return ShapeDesc::capsule(dimension(s), dimension(s), axis);
    case 3:
      return ShapeDesc::cylinder(dimension(s), dimension(s), axis);
    case 4:
      return ShapeDesc::cone(dimension(s), dimension(s), axis);
    case 5: {
      std::vector<Vec3> p;
      for (std::uint32_t i = 3 + s.below(10); i > 0; --i) p.push_back(point(s, 0.6f));
      return ShapeDesc::convexHull(std::move(p), s.uniform(0.0f, 0.05f));
    }
    case 6: {
      std::vector<bridge::ShapeChild> c;
      for (std::uint32_t i = 1 + s.below(3); i > 0; --i) {
        bridge::ShapeChild child;
        child.pose.position = point(s, 0.5f);
        child.shape = depth < 1 && s.chance(10) ? shape(s, depth + 1) : convexShape(s, depth);
        c.push_back(std::move(child));
      }
      return ShapeDesc::compound(std::move(c));
    }
    default: {
      // A box-shaped closed mesh, its corners moved; a triangle sometimes flipped or broken.
      std::vector<Vec3> v;
      for (int i = 0; i < 8; ++i)
        v.push_back(Vec3(i & 1 ? 0.4f : -0.4f, i & 2 ? 0.3f : -0.3f, i & 4 ? 0.5f : -0.5f) +
                    point(s, 0.08f));
      std::vector<std::array<std::uint32_t, 3>> t = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6},
                                                     {0, 1, 4}, {1, 5, 4}, {2, 6, 3}, {3, 6, 7},
                                                     {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
      if (s.chance(10)) std::swap(t[0][1], t[0][2]);
      if (s.chance(5)) t[3][0] = 8 + s.below(4);
      return ShapeDesc::triangleMesh(std::move(v), std::move(t));
    }
  }
}

ShapeDesc convexShape(DecisionSource& s, int depth) {
  ShapeDesc r = shape(s, depth + 1);
  if (r.type == bridge::ShapeType::Compound || r.type == bridge::ShapeType::TriangleMesh)
    r = ShapeDesc::sphere(dimension(s));
  return r;
}

[[noreturn]] void broken(const std::string& what, const ShapeDesc& s) {
  throw PropertyViolation(std::string("bridge, shape ") + bridge::toString(s.type) + ": " + what);
}

}  // namespace

void fuzzBridge(const std::uint8_t* data, std::size_t size) {
  ByteSource src(data, size);
  const ShapeDesc s = shape(src);
  const float mass = src.chance(5) ? -1.0f : src.uniform(0.05f, 50.0f);
  bridge::MassProperties mp{mass, Vec3::Constant(mass * 0.1f)};
  try {
    bridge::validate(s);
    if (mass > 0.0f && !src.chance(10)) mp.inertia = bridge::bulletLocalInertia(s, mass);
  } catch (const Error&) {
  }
  bridge::ClusterSettings cs;
  cs.particleRadius = src.chance(3) ? 0.0f : src.uniform(0.04f, 0.3f);
  cs.model = bridge::ClusterModel(src.below(3));
  cs.diagonalLinks = src.chance(50);
  cs.maxParticles = 20000;
  std::shared_ptr<const bridge::ClusterTemplate> t;
  try {
    t = bridge::buildClusterTemplate(s, mp, cs);
  } catch (const Error&) {
    return;  // refused with the promised error
  }
  // The template's promise: mass, centre of mass and inertia equal the body's, up to float
  // rounding of sums over the particles (relative 1e-4; 1e-3 of the largest moment).
  double m = 0.0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < t->size(); ++i) {
    m += t->masses[i];
    c += double(t->masses[i]) * t->restOffsets[i].cast<double>();
  }
  const double extent =
      t->restOffsets.empty()
          ? 0.0
          : std::max_element(t->restOffsets.begin(), t->restOffsets.end(),
                             [](const Vec3& a, const Vec3& b) { return a.norm() < b.norm(); })
                ->norm();
  if (std::abs(m - mass) > 1e-4 * mass) broken("template mass " + std::to_string(m), s);
  if (c.norm() > 1e-4 * mass * (extent + 1e-3)) broken("template centre of mass off", s);
  const Eigen::Matrix3d inertia = bridge::particleInertia(*t);
  const double scale = mp.inertia.cast<double>().maxCoeff();
  if ((inertia - mp.inertia.cast<double>().asDiagonal().toDenseMatrix()).norm() > 1e-3 * scale) {
    std::ostringstream o;
    o << "template inertia\n" << inertia << "\nwanted " << mp.inertia.transpose();
    broken(o.str(), s);
  }
  // Rigid -> cluster -> rigid.
  bridge::RigidState st;
  st.mass = mass;
  st.inertia = mp.inertia;
  st.position = point(src, 100.0f);
  st.orientation = pbd::Quat(Eigen::AngleAxisf(
      src.uniform(-3.1f, 3.1f), (point(src, 1.0f) + Vec3(0, 0, 1e-3f)).normalized()));
  st.linearVelocity = point(src, 10.0f);
  st.angularVelocity = point(src, 10.0f);
  bridge::ConversionReport in;
  const pbd::GroupDef g = bridge::rigidToCluster(*t, st, &in);
  std::vector<Vec3> x, v;
  for (const pbd::ParticleDef& p : g.particles) {
    x.push_back(p.position);
    v.push_back(p.velocity);
  }
  bridge::RigidConversion back;
  try {
    back = bridge::clusterToRigid(*t, x, v);
  } catch (const Error& e) {
    if (t->size() >= 2)
      broken(std::string("clusterToRigid refused its own cluster: ") + e.what(), s);
    return;
  }
  // Momenta of the particles are the body's (float rounding of the sums, relative 1e-4 for
  // linear, 1e-3 for angular plus an absolute floor), and the fitted body is the one we had.
  auto near = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double rel, double abs) {
    return (a - b).norm() <= rel * std::max(a.norm(), b.norm()) + abs;
  };
  const double pScale = mass * (st.linearVelocity.norm() + st.angularVelocity.norm() * extent);
  if (!near(in.linearMomentumBefore, in.linearMomentumAfter, 1e-4, 1e-5 * pScale + 1e-6) ||
      !near(back.report.linearMomentumBefore, back.report.linearMomentumAfter, 1e-4,
            1e-5 * pScale + 1e-6))
    broken("linear momentum not conserved", s);
  const double lScale = pScale * (extent + 1e-3);
  if (!near(in.angularMomentumBefore, in.angularMomentumAfter, 1e-3, 1e-5 * lScale + 1e-6) ||
      !near(back.report.angularMomentumBefore, back.report.angularMomentumAfter, 1e-3,
            1e-5 * lScale + 1e-6))
    broken("angular momentum not conserved", s);
  if (!near(back.state.position.cast<double>(), st.position.cast<double>(), 0.0,
            1e-5 * (st.position.norm() + extent) + 1e-6))
    broken("round trip moved the centre of mass", s);
  if (!near(back.state.linearVelocity.cast<double>(), st.linearVelocity.cast<double>(), 1e-4,
            1e-5 * (pScale / mass) + 1e-6))
    broken("round trip changed the velocity", s);
}

}  // namespace chimera::fuzz
