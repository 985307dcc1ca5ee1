// Sampling a shape into particles and matching the rigid body's inertia exactly (PHYSICS.md 7).
#include <chimera/bridge/cluster_template.h>

#include "moments.h"

#include <algorithm>
#include <numbers>

namespace chimera::bridge {

using detail::fail;
using detail::Mat3d;

namespace {

// A shape prepared for many point-containment queries: hull planes computed once.
class PreparedShape {
 public:
  explicit PreparedShape(const ShapeDesc& s) : s_(s) {
    if (s.type == ShapeType::ConvexHull) buildPlanes();
    for (const ShapeChild& c : s.children) children_.emplace_back(c.shape);
  }

  bool contains(const Vec3d& p) const {
    switch (s_.type) {
      case ShapeType::Box:
        return (p.cwiseAbs().array() <= s_.halfExtents.cast<double>().array()).all();
      case ShapeType::Sphere:
        return p.norm() <= s_.radius;
      case ShapeType::Capsule: {
        Vec3d q = p;
        q[s_.axis] -= std::clamp(p[s_.axis], -double(s_.halfHeight), double(s_.halfHeight));
        return q.norm() <= s_.radius;
      }
      case ShapeType::Cylinder:
        return std::fabs(p[s_.axis]) <= s_.halfHeight && radial(p) <= s_.radius;
      case ShapeType::Cone: {
        // Bullet's cone: base of radius r at -h/2, apex at +h/2 along the axis.
        const double a = p[s_.axis], h = s_.halfHeight;
        if (std::fabs(a) > h) return false;
        return radial(p) <= s_.radius * (h - a) / (2.0 * h);
      }
      case ShapeType::ConvexHull:
        for (const Plane& pl : planes_)
          if (pl.n.dot(p) > pl.d) return false;
        return true;
      case ShapeType::Compound:
        for (std::size_t i = 0; i < children_.size(); ++i) {
          const ShapeChild& c = s_.children[i];
          const Vec3d local =
              c.pose.orientation.cast<double>().conjugate() * (p - c.pose.position.cast<double>());
          if (children_[i].contains(local)) return true;
        }
        return false;
      case ShapeType::TriangleMesh:
        return windingNumber(p) > 0.5;
    }
    return false;
  }

 private:
  struct Plane {
    Vec3d n;
    double d;
  };

  double radial(const Vec3d& p) const {
    const int i = (s_.axis + 1) % 3, j = (s_.axis + 2) % 3;
    return std::hypot(p[i], p[j]);
  }

  // Generalised winding number (sum of solid angles / 4 pi, Van Oosterom & Strackee 1983):
  // 1 inside a closed outward-oriented mesh, 0 outside, robust to small cracks.
  double windingNumber(const Vec3d& p) const {
    double total = 0;
    for (const auto& t : s_.triangles) {
      const Vec3d a = s_.points[t[0]].cast<double>() - p;
      const Vec3d b = s_.points[t[1]].cast<double>() - p;
      const Vec3d c = s_.points[t[2]].cast<double>() - p;
      const double la = a.norm(), lb = b.norm(), lc = c.norm();
      const double num = a.dot(b.cross(c));
      const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
      total += 2.0 * std::atan2(num, den);
    }
    return total / (4.0 * std::numbers::pi);
  }

  // Hull faces by brute force over triples of candidate vertices: a plane through three of
  // them with every candidate behind it is a face plane. Candidates are the extreme points in
  // 98 directions when there are many points (a subset of the hull vertices, so the sampled
  // region is at most slightly smaller than the hull; the inertia map fixes the moments).
  void buildPlanes() {
    std::vector<Vec3d> cand;
    if (s_.points.size() <= 40) {
      for (const Vec3& p : s_.points) cand.push_back(p.cast<double>());
    } else {
      std::vector<std::size_t> idx;
      const int nd = 98;
      for (int k = 0; k < nd; ++k) {
        const double z = 1.0 - (2.0 * k + 1.0) / nd;
        const double rr = std::sqrt(std::max(0.0, 1.0 - z * z));
        const double phi = k * std::numbers::pi * (3.0 - std::sqrt(5.0));
        const Vec3d dir(rr * std::cos(phi), rr * std::sin(phi), z);
        std::size_t best = 0;
        for (std::size_t i = 1; i < s_.points.size(); ++i)
          if (s_.points[i].cast<double>().dot(dir) > s_.points[best].cast<double>().dot(dir))
            best = i;
        idx.push_back(best);
      }
      std::sort(idx.begin(), idx.end());
      idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
      for (std::size_t i : idx) cand.push_back(s_.points[i].cast<double>());
    }
    double scale = 0;
    for (const Vec3d& p : cand) scale = std::max(scale, p.cwiseAbs().maxCoeff());
    const double eps = 1e-9 * std::max(scale, 1e-6);
    const std::size_t n = cand.size();
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j)
        for (std::size_t k = j + 1; k < n; ++k) {
          Vec3d nrm = (cand[j] - cand[i]).cross(cand[k] - cand[i]);
          const double len = nrm.norm();
          if (!(len > 1e-12 * scale * scale)) continue;
          nrm /= len;
          bool front = false, back = false;
          for (const Vec3d& p : cand) {
            const double d = nrm.dot(p - cand[i]);
            front |= d > eps;
            back |= d < -eps;
            if (front && back) break;
          }
          if (front && back) continue;
          if (front) nrm = -nrm;
          planes_.push_back({nrm, nrm.dot(cand[i]) + eps});
        }
  }

  const ShapeDesc& s_;
  std::vector<Plane> planes_;
  std::vector<PreparedShape> children_;
};

void validateSettings(const ClusterSettings& c) {
  if (!(std::isfinite(c.particleRadius) && c.particleRadius > 0.0f))
    fail("ClusterSettings.particleRadius must be finite and > 0, got ", c.particleRadius);
  if (!(c.shapeMatchStiffness > 0.0f && c.shapeMatchStiffness <= 1.0f))
    fail("ClusterSettings.shapeMatchStiffness must be in (0, 1], got ", c.shapeMatchStiffness);
  if (!(std::isfinite(c.linkCompliance) && c.linkCompliance >= 0.0f))
    fail("ClusterSettings.linkCompliance must be finite and >= 0, got ", c.linkCompliance);
  if (!(c.breakForce > 0.0f)) fail("ClusterSettings.breakForce must be > 0, got ", c.breakForce);
  if (!(c.breakStrain > 0.0f)) fail("ClusterSettings.breakStrain must be > 0, got ", c.breakStrain);
  if (c.maxParticles < 1) fail("ClusterSettings.maxParticles must be >= 1, got 0");
  if (int(c.model) > 2) fail("ClusterSettings.model has an unknown value ", int(c.model));
}

struct Lattice {
  Eigen::Vector3i n;  // cells per axis
  std::vector<Vec3d> points;
  std::vector<Eigen::Vector3i> cells;
};

}  // namespace

Eigen::Matrix3d particleInertia(const ClusterTemplate& t) {
  return detail::pointInertia(t.restOffsets, t.masses);
}

std::shared_ptr<const ClusterTemplate> buildClusterTemplate(const ShapeDesc& shape,
                                                            const MassProperties& mass,
                                                            const ClusterSettings& settings) {
  validate(shape);
  validate(mass);
  validateSettings(settings);

  const pbd::Aabb box = coreBounds(shape);
  const Vec3d lo = box.min.cast<double>(), ext = (box.max - box.min).cast<double>();
  const double r = settings.particleRadius;
  if (0.5 * ext.maxCoeff() < r)
    fail("ShapeDesc(", toString(shape.type), ") is smaller than one particle: largest half extent ",
         0.5 * ext.maxCoeff(), " m < ClusterSettings.particleRadius ", r, " m");

  // Cell-centred lattice, spacing 2r, never fewer than two cells along an axis; refined while
  // the kept points do not span two layers in every direction (cone tips, thin children).
  const PreparedShape prepared(shape);
  Lattice lat;
  Eigen::Vector3i n;
  for (int k = 0; k < 3; ++k) n[k] = std::max(2, int(std::lround(ext[k] / (2.0 * r))));
  bool ok = false;
  for (int refine = 0; refine < 5 && !ok; ++refine, n *= 2) {
    const double cells = double(n[0]) * n[1] * n[2];
    if (cells > 8.0 * settings.maxParticles + 64.0) {
      if (refine > 0) break;  // refining for thinness ran out of budget: "too thin" below
      fail("Sampling ", toString(shape.type), " with ClusterSettings.particleRadius ", r,
           " m needs a lattice of ", cells, " cells, more than 8 x ClusterSettings.maxParticles ",
           settings.maxParticles);
    }
    lat.n = n;
    lat.points.clear();
    lat.cells.clear();
    for (int i = 0; i < n[0]; ++i)
      for (int j = 0; j < n[1]; ++j)
        for (int k = 0; k < n[2]; ++k) {
          const Vec3d p =
              lo + Vec3d((i + 0.5) / n[0], (j + 0.5) / n[1], (k + 0.5) / n[2]).cwiseProduct(ext);
          if (prepared.contains(p)) {
            lat.points.push_back(p);
            lat.cells.emplace_back(i, j, k);
          }
        }
    if (lat.points.size() > settings.maxParticles)
      fail("Sampling ", toString(shape.type), " with ClusterSettings.particleRadius ", r,
           " m needs ", lat.points.size(), " particles > ClusterSettings.maxParticles ",
           settings.maxParticles);
    if (lat.points.size() < 8) continue;
    Eigen::Vector3i minC = lat.cells[0], maxC = lat.cells[0];
    for (const auto& c : lat.cells) {
      minC = minC.cwiseMin(c);
      maxC = maxC.cwiseMax(c);
    }
    if (((maxC - minC).array() < 1).any()) continue;
    Vec3d mean = Vec3d::Zero();
    for (const Vec3d& p : lat.points) mean += p;
    mean /= double(lat.points.size());
    Mat3d s = Mat3d::Zero();
    for (const Vec3d& p : lat.points) s += (p - mean) * (p - mean).transpose();
    const Vec3d ev = Eigen::SelfAdjointEigenSolver<Mat3d>(s).eigenvalues();
    ok = ev[0] > 1e-8 * ev[2];
  }
  if (!ok)
    fail("ShapeDesc(", toString(shape.type), ") is too thin for ClusterSettings.particleRadius ", r,
         " m: the sample does not span two layers in every direction");

  const std::size_t count = lat.points.size();
  auto t = std::make_shared<ClusterTemplate>();
  t->shape = shape;
  t->massProperties = mass;
  t->settings = settings;
  const double mi = double(mass.mass) / double(count);
  t->masses.assign(count, float(mi));

  // Shift: sum m_i r_i = 0.
  Vec3d mean = Vec3d::Zero();
  for (const Vec3d& p : lat.points) mean += p;
  mean /= double(count);
  t->samplingShift = (-mean).cast<float>();
  Mat3d s = Mat3d::Zero();
  for (Vec3d& p : lat.points) {
    p -= mean;
    s += mi * p * p.transpose();
  }
  // Target second moment S* = tr(I)/2 Id - I (diagonal); its entries are >= 0 exactly when the
  // inertia satisfies the triangle inequality (validated above; clamp the rounding).
  const Vec3d ib = mass.inertia.cast<double>();
  const Vec3d target = (Vec3d::Constant(0.5 * ib.sum()) - ib).cwiseMax(0.0);
  const Eigen::SelfAdjointEigenSolver<Mat3d> es(s);
  const Mat3d sInvSqrt = es.eigenvectors() *
                         es.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() *
                         es.eigenvectors().transpose();
  const Mat3d tmap = target.cwiseSqrt().asDiagonal() * sInvSqrt;
  t->inertiaMap = tmap.cast<float>();
  t->restOffsets.resize(count);
  for (std::size_t i = 0; i < count; ++i) t->restOffsets[i] = (tmap * lat.points[i]).cast<float>();

  if (settings.model != ClusterModel::ShapeMatching) {
    std::vector<std::int32_t> grid(std::size_t(lat.n[0]) * lat.n[1] * lat.n[2], -1);
    auto at = [&lat](const Eigen::Vector3i& c) {
      return (std::size_t(c[0]) * lat.n[1] + c[1]) * lat.n[2] + c[2];
    };
    for (std::size_t i = 0; i < count; ++i) grid[at(lat.cells[i])] = std::int32_t(i);
    static const int kOffsets[13][3] = {{1, 0, 0},  {0, 1, 0},  {0, 0, 1},  {1, 1, 0},  {1, -1, 0},
                                        {1, 0, 1},  {1, 0, -1}, {0, 1, 1},  {0, 1, -1}, {1, 1, 1},
                                        {1, 1, -1}, {1, -1, 1}, {1, -1, -1}};
    const int offsetCount = settings.diagonalLinks ? 13 : 3;
    for (std::size_t i = 0; i < count; ++i)
      for (int o = 0; o < offsetCount; ++o) {
        const Eigen::Vector3i c =
            lat.cells[i] + Eigen::Vector3i(kOffsets[o][0], kOffsets[o][1], kOffsets[o][2]);
        if ((c.array() < 0).any() || (c.array() >= lat.n.array()).any()) continue;
        const std::int32_t j = grid[at(c)];
        if (j < 0) continue;
        t->links.push_back(
            {std::uint32_t(i), std::uint32_t(j), (t->restOffsets[i] - t->restOffsets[j]).norm()});
      }
  }
  return t;
}

}  // namespace chimera::bridge
