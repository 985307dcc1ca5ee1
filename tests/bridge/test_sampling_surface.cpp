// Sampling keeps every particle sphere inside the body's collision surface, with positive
// masses that match mass, centre of mass and inertia exactly (bridge/README.md, "Sampling").
#include "bridge_fixtures.h"

#include <cstdio>
#include <map>

namespace chimera::bridge::test {
namespace {

// Depth of p below the collision surface (> 0 inside), computed here independently of the
// sampler, exact for every case used (or, for compounds, a lower bound: the deepest child).
double radial(const Vec3d& p, int axis) {
  return std::hypot(p[(axis + 1) % 3], p[(axis + 2) % 3]);
}

// Distance from q to the segment ab in the plane.
double segmentDistance(const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                       const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((q - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (q - (a + t * ab)).norm();
}

// Outward face planes (n, d: n.x <= d inside) of the hull of `pts`, by brute force.
std::vector<std::pair<Vec3d, double>> hullPlanes(const std::vector<Vec3>& pts) {
  std::vector<std::pair<Vec3d, double>> planes;
  for (std::size_t i = 0; i < pts.size(); ++i)
    for (std::size_t j = i + 1; j < pts.size(); ++j)
      for (std::size_t k = j + 1; k < pts.size(); ++k) {
        const Vec3d a = pts[i].cast<double>();
        Vec3d n = (pts[j].cast<double>() - a).cross(pts[k].cast<double>() - a);
        if (n.norm() < 1e-12) continue;
        n.normalize();
        int above = 0, below = 0;
        for (const Vec3& p : pts) {
          const double d = n.dot(p.cast<double>() - a);
          above += d > 1e-9;
          below += d < -1e-9;
        }
        if (above && below) continue;
        if (above) n = -n;
        planes.push_back({n, n.dot(a)});
      }
  return planes;
}

using Planes = std::vector<std::pair<Vec3d, double>>;

// Hull planes, computed once per hull of the shape (children included), in shape order.
void collectPlanes(const ShapeDesc& s, std::vector<Planes>& out) {
  if (s.type == ShapeType::ConvexHull) out.push_back(hullPlanes(s.points));
  for (const ShapeChild& c : s.children) collectPlanes(c.shape, out);
}

double depthImpl(const ShapeDesc& s, const Vec3d& p, const std::vector<Planes>& planes,
                 std::size_t& next) {
  switch (s.type) {
    case ShapeType::Box:
      return (s.halfExtents.cast<double>() - p.cwiseAbs()).minCoeff();
    case ShapeType::Sphere:
      return s.radius - p.norm();
    case ShapeType::Capsule: {
      Vec3d q = p;
      q[s.axis] -= std::clamp(p[s.axis], -double(s.halfHeight), double(s.halfHeight));
      return s.radius - q.norm();
    }
    case ShapeType::Cylinder:
      return std::min(s.halfHeight - std::fabs(p[s.axis]), s.radius - radial(p, s.axis));
    case ShapeType::Cone: {  // apex at +h, base of radius r at -h; surface = core + margin
      const double h = s.halfHeight, a = p[s.axis], rho = radial(p, s.axis);
      const double side = segmentDistance({rho, a}, {s.radius, -h}, {0.0, h});
      const bool inside = a >= -h && rho <= s.radius * (h - a) / (2.0 * h);
      return (inside ? std::min(a + h, side) : -side) + s.margin;
    }
    case ShapeType::ConvexHull: {
      double d = 1e30;
      for (const auto& [n, off] : planes[next++]) d = std::min(d, off - n.dot(p));
      return d + s.margin;
    }
    case ShapeType::Compound: {
      double d = -1e30;
      for (const ShapeChild& c : s.children)
        d = std::max(d, depthImpl(c.shape,
                                  c.pose.orientation.cast<double>().conjugate() *
                                      (p - c.pose.position.cast<double>()),
                                  planes, next));
      return d;
    }
    case ShapeType::TriangleMesh: {  // convex meshes only here: the planes of the triangles
      double d = 1e30;
      for (const auto& t : s.triangles) {
        const Vec3d a = s.points[t[0]].cast<double>();
        const Vec3d n = (s.points[t[1]].cast<double>() - a)
                            .cross(s.points[t[2]].cast<double>() - a)
                            .normalized();
        d = std::min(d, n.dot(a - p));
      }
      return d;
    }
  }
  return -1e30;
}

struct Depth {
  explicit Depth(const ShapeDesc& s) : shape(s) { collectPlanes(s, planes); }
  double operator()(const Vec3d& p) const {
    std::size_t next = 0;
    return depthImpl(shape, p, planes, next);
  }
  const ShapeDesc& shape;
  std::vector<Planes> planes;
};

// The solid's own mass properties about its centroid, from a fine uniform lattice (spacing
// 1/60 of the largest extent) inside the surface: a physically consistent, reachable target.
MassProperties solidProperties(const ShapeDesc& s, float mass) {
  const pbd::Aabb b = localBounds(s);
  const Vec3d lo = b.min.cast<double>(), ext = (b.max - b.min).cast<double>();
  const double h = ext.maxCoeff() / 60.0;
  const Depth depth(s);
  std::vector<Vec3d> pts;
  for (double x = lo.x() + 0.5 * h; x < lo.x() + ext.x(); x += h)
    for (double y = lo.y() + 0.5 * h; y < lo.y() + ext.y(); y += h)
      for (double z = lo.z() + 0.5 * h; z < lo.z() + ext.z(); z += h)
        if (depth({x, y, z}) >= 0) pts.emplace_back(x, y, z);
  Vec3d c = Vec3d::Zero();
  for (const Vec3d& p : pts) c += p / double(pts.size());
  Eigen::Matrix3d sec = Eigen::Matrix3d::Zero();
  for (const Vec3d& p : pts) sec += (p - c) * (p - c).transpose() * (mass / double(pts.size()));
  const Vec3d i = (sec.trace() * Eigen::Matrix3d::Identity() - sec).diagonal();
  return {mass, i.cast<float>()};
}

struct Check {
  double overshoot = 0;  // max over particles of r - depth, m (test-side depth)
  double minMassRatio = 1e30;
  std::string path;
};

const char* pathName(SamplingPath p) {
  switch (p) {
    case SamplingPath::MomentMatchedMasses:
      return "MomentMatchedMasses";
    case SamplingPath::PositiveMasses:
      return "PositiveMasses";
    case SamplingPath::BlendedMap:
      return "BlendedMap";
  }
  return "?";
}

// Masses positive (>= 1e-3 of the mean, the sampler's floor), sum m = M (1e-6 relative: float
// masses), sum m r = 0 (1e-6 m: float offsets), full inertia = diag(target) (1e-5 relative, the
// issue's bound; the solve is exact to 1e-10 in double, float rounding is ~1e-7).
Check checkTemplate(const ShapeDesc& shape, const MassProperties& mp, float radius) {
  const auto t = buildClusterTemplate(shape, mp, settingsFor(radius));
  const Depth depth(shape);
  Check c;
  c.path = pathName(t->samplingPath);
  double m = 0;
  Vec3d mr = Vec3d::Zero();
  for (std::size_t i = 0; i < t->size(); ++i) {
    m += t->masses[i];
    mr += double(t->masses[i]) * t->restOffsets[i].cast<double>();
  }
  for (std::size_t i = 0; i < t->size(); ++i) {
    c.minMassRatio = std::min(c.minMassRatio, t->masses[i] * double(t->size()) / m);
    c.overshoot = std::max(
        c.overshoot, double(t->settings.particleRadius) - depth(t->restOffsets[i].cast<double>()));
  }
  EXPECT_GE(c.minMassRatio, 1e-3 * (1 - 1e-6));
  EXPECT_LE(relErr(m, double(mp.mass)), 1e-6);
  EXPECT_LE(mr.norm() / m, 1e-6);
  EXPECT_LE(relErr(particleInertia(*t), Eigen::Matrix3d(mp.inertia.cast<double>().asDiagonal())),
            1e-5);
  // The reported overshoot is conservative (its cone and compound depths are lower bounds).
  EXPECT_GE(double(t->surfaceOvershoot), c.overshoot - 1e-6);
  if (t->samplingPath != SamplingPath::BlendedMap) {
    EXPECT_EQ(t->inertiaMap, Mat3::Identity());
    EXPECT_EQ(t->mapBlend, 0.0f);
  }
  return c;
}

// Shapes of every type, several radii and aspect ratios, each comfortably larger than its
// particles (>= ~8 radii across), with the solid's own inertia as target.
std::vector<NamedShape> surfaceShapes() {
  std::vector<ShapeChild> two;
  two.push_back(
      {Pose{Vec3(-0.25f, 0.0f, 0.0f), Quat::Identity()}, ShapeDesc::box(Vec3(0.3f, 0.2f, 0.2f))});
  two.push_back({Pose{Vec3(0.35f, 0.0f, 0.0f), Quat::Identity()}, ShapeDesc::sphere(0.25f)});
  const std::vector<Vec3> octa = {{0.5f, 0, 0},  {-0.5f, 0, 0}, {0, 0.4f, 0},
                                  {0, -0.4f, 0}, {0, 0, 0.3f},  {0, 0, -0.3f}};
  return {{"Box", ShapeDesc::box(Vec3(0.5f, 0.3f, 0.2f))},
          {"Cube", ShapeDesc::box(Vec3::Constant(0.4f))},
          {"LongBox", ShapeDesc::box(Vec3(1.0f, 0.2f, 0.25f))},
          {"Sphere", ShapeDesc::sphere(0.4f)},
          {"CapsuleY", ShapeDesc::capsule(0.25f, 0.3f, 1)},
          {"CapsuleX", ShapeDesc::capsule(0.2f, 0.6f, 0)},
          {"CylinderY", ShapeDesc::cylinder(0.3f, 0.25f, 1)},
          {"CylinderZ", ShapeDesc::cylinder(0.25f, 0.5f, 2)},
          {"ConeY", ShapeDesc::cone(0.35f, 0.4f, 1)},
          {"ConeX", ShapeDesc::cone(0.3f, 0.35f, 0)},
          {"HullOctahedron", ShapeDesc::convexHull(octa, 0.02f)},
          {"HullIrregular", irregularHull()},
          {"Compound", ShapeDesc::compound(std::move(two))},
          {"MeshBox", boxMesh(Vec3(0.4f, 0.25f, 0.3f))}};
}

// No particle sphere crosses the surface: depth of every centre >= r - 1e-6 m. The 1e-6 m is
// float rounding: offsets and shape dimensions are floats (~6e-8 m at 0.5 m); the sampler's
// own acceptance is exact in double.
TEST(SamplingSurface, EveryShapeTypeKeepsItsSpheresInsideWithExactMoments) {
  std::map<std::string, int> paths;
  double worst = -1e30;
  for (const auto& [name, shape] : surfaceShapes())
    for (float radius : {0.04f, 0.03f}) {
      SCOPED_TRACE(name + " r=" + std::to_string(radius));
      const MassProperties mp = solidProperties(shape, 3.0f);
      const Check c = checkTemplate(shape, mp, radius);
      // Cones excepted: Bullet's cone frame puts the centre of mass at half height, h/2 above
      // the solid's centroid, and lifting it there needs more mass in the tip than points at
      // depth >= r there can carry (no positive masses: BlendedMap).
      if (shape.type != ShapeType::Cone) {
        EXPECT_LE(c.overshoot, 1e-6);
        EXPECT_NE(c.path, "BlendedMap");
      }
      worst = std::max(worst, c.overshoot);
      ++paths[c.path];
      std::printf("[ surface ] %-15s r %.3f  %-19s overshoot %+.2e m  min m/mean %.3f\n",
                  name.c_str(), radius, c.path.c_str(), c.overshoot, c.minMassRatio);
    }
  for (const auto& [p, n] : paths) std::printf("[ surface ] path %s: %d\n", p.c_str(), n);
  std::printf("[ surface ] max overshoot %.2e m (negative: every sphere inside)\n", worst);
}

// Bullet's inertia (the body's real one, bounding-box approximations included): always exact
// and positive; every sphere inside whenever positive masses exist for the inset lattice (the
// mass paths); otherwise the blend reports its overshoot.
TEST(SamplingSurface, BulletInertiaIsExactAndInsideOnTheMassPaths) {
  std::map<std::string, int> paths;
  for (const auto& [name, shape] : everyShape()) {
    SCOPED_TRACE(name);
    const MassProperties mp{2.5f, bulletLocalInertia(shape, 2.5f)};
    const Check c = checkTemplate(shape, mp, 0.04f);
    if (c.path != "BlendedMap") {
      EXPECT_LE(c.overshoot, 1e-6);
    }
    ++paths[c.path];
    std::printf("[ bullet  ] %-13s %-19s overshoot %+.2e m  min m/mean %.3f\n", name.c_str(),
                c.path.c_str(), c.overshoot, c.minMassRatio);
  }
  // Box, sphere and the two cylinders: Bullet's inertia is the solid's. Capsule, cone, hull,
  // compound and mesh get bounding-box inertias larger than any inset sample can reach
  // (BlendedMap).
  EXPECT_GE(paths["MomentMatchedMasses"] + paths["PositiveMasses"], 4);
}

// The brick: half extent 0.3 m, r = 0.05 m. Before, the inertia map moved the outer
// centres from 0.25 to ~0.2535 m (spheres 3.5 mm past the surface); now the positions stay and
// the outermost sphere reaches at most 0.3 m (1e-6 m: float rounding).
TEST(SamplingSurface, BrickOutermostSphereStaysWithinItsFace) {
  const ShapeDesc brick = ShapeDesc::box(Vec3::Constant(0.3f));
  const auto t =
      buildClusterTemplate(brick, {2.0f, bulletLocalInertia(brick, 2.0f)}, settingsFor(0.05f));
  EXPECT_EQ(t->samplingPath, SamplingPath::MomentMatchedMasses);
  EXPECT_EQ(t->size(), 216u);
  float outer = 0;
  for (const Vec3& r : t->restOffsets) outer = std::max(outer, r.cwiseAbs().maxCoeff());
  EXPECT_NEAR(outer, 0.25f, 1e-6f);
  EXPECT_LE(outer + 0.05f, 0.3f + 1e-6f);
  EXPECT_EQ(t->surfaceOvershoot, 0.0f);
  EXPECT_LE(relErr(particleInertia(*t),
                   Eigen::Matrix3d(t->massProperties.inertia.cast<double>().asDiagonal())),
            1e-5);
}

// A wall brick 0.4 x 0.2 x 0.2 m asked for with 5 cm particles: across its 0.2 m thickness a
// sphere centre lies at most 5 cm from the middle, a second moment of 0.0025 m^2 against the
// solid's 0.0033, so no masses can match its inertia with every sphere inside. The sampler
// lowers the radius (5 cm x 0.85^k) to the first that can: 3.6 cm (k = 2, 54 particles), every
// sphere inside (1e-6 m), moments exact. Before, the blended inertia map pushed the spheres
// 7.7 mm out of the faces, and touching bricks started overlapping.
TEST(SamplingSurface, ThinBrickLowersTheRadiusInsteadOfCrossingItsFaces) {
  const ShapeDesc brick = ShapeDesc::box(Vec3(0.2f, 0.1f, 0.1f));
  const auto t =
      buildClusterTemplate(brick, {2.0f, bulletLocalInertia(brick, 2.0f)}, settingsFor(0.05f));
  EXPECT_NE(t->samplingPath, SamplingPath::BlendedMap);
  EXPECT_NEAR(t->settings.particleRadius, 0.05f * 0.85f * 0.85f, 1e-6f);
  EXPECT_EQ(t->size(), 54u);
  EXPECT_LE(t->surfaceOvershoot, 1e-6f);
  const Check c = checkTemplate(brick, {2.0f, bulletLocalInertia(brick, 2.0f)}, 0.05f);
  EXPECT_LE(c.overshoot, 1e-6);
}

// 50 seeded random bodies (every type, the round-trip test's distribution of sizes, radius =
// largest half extent / 8) with the solid's own inertia: exact, positive, inside.
TEST(SamplingSurface, FiftySeededRandomBodies) {
  Rng rng(777u);
  std::map<std::string, int> paths;
  int massPaths = 0;
  double worst = -1e30;
  for (int c = 0; c < 50; ++c) {
    SCOPED_TRACE(c);
    const double size = rng.uniform(0.2, 1.0);
    auto dim = [&] { return float(size * rng.uniform(0.4, 1.0)); };
    ShapeDesc shape;
    switch (rng.below(8)) {
      case 0:
        shape = ShapeDesc::box(Vec3(dim(), dim(), dim()));
        break;
      case 1:
        shape = ShapeDesc::sphere(dim());
        break;
      case 2:
        shape = ShapeDesc::capsule(dim() * 0.5f, dim(), int(rng.below(3)));
        break;
      case 3:
        shape = ShapeDesc::cylinder(dim(), dim(), int(rng.below(3)));
        break;
      case 4:
        shape = ShapeDesc::cone(dim(), dim(), int(rng.below(3)));
        break;
      case 5: {
        std::vector<Vec3> pts;
        for (int k = 0; k < 12; ++k) pts.push_back(rng.vec(-size, size));
        shape = ShapeDesc::convexHull(pts, 0.02f);
        break;
      }
      case 6:
        shape = boxMesh(Vec3(dim(), dim(), dim()));
        break;
      default: {
        std::vector<ShapeChild> ch;
        ch.push_back({Pose{rng.vec(-0.2 * size, 0.2 * size), rng.rotation()},
                      ShapeDesc::box(Vec3(dim(), dim(), dim()))});
        ch.push_back({Pose{rng.vec(-0.5 * size, 0.5 * size), Quat::Identity()},
                      ShapeDesc::sphere(dim() * 0.6f)});
        shape = ShapeDesc::compound(std::move(ch));
      }
    }
    const pbd::Aabb b = coreBounds(shape);
    const float radius = 0.5f * (b.max - b.min).maxCoeff() / 8.0f;
    const MassProperties mp = solidProperties(shape, float(rng.uniform(0.5, 20.0)));
    const Check k = checkTemplate(shape, mp, radius);
    ++paths[k.path + " " + toString(shape.type)];
    massPaths += k.path != "BlendedMap";
    worst = std::max(worst, k.overshoot);
    if (k.path != "BlendedMap") {
      EXPECT_LE(k.overshoot, 1e-6);
    }
  }
  for (const auto& [p, n] : paths) std::printf("[ random  ] %s: %d\n", p.c_str(), n);
  std::printf("[ random  ] max overshoot %.2e m, mass paths %d / 50\n", worst, massPaths);
  // Measured 29 / 50 (boxes, meshes, spheres, most cylinders; coarse capsules, cones, hulls
  // and compounds blend): a regression guard.
  EXPECT_GE(massPaths, 25);
}

}  // namespace
}  // namespace chimera::bridge::test
