// Sampling a shape into particles and matching the rigid body's inertia exactly
// (bridge/README.md, "Sampling").
#include <chimera/bridge/cluster_template.h>

#include "mass_moments.h"

#include <chimera/pbd/detail/closest_point.h>

#include <algorithm>
#include <limits>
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
          const Vec3d local = compoundToChild(c, p);
          if (children_[i].contains(local)) return true;
        }
        return false;
      case ShapeType::TriangleMesh:
        return windingNumber(p) > 0.5;
    }
    return false;
  }

  // Depth of p below the collision surface, m (> 0 inside): exact for boxes, spheres, capsules,
  // cylinders, cones, hulls (of the planes found) and meshes; for compounds the deepest child's
  // (exact outside, a lower bound inside).
  double depth(const Vec3d& p) const {
    switch (s_.type) {
      case ShapeType::Box:
        return (s_.halfExtents.cast<double>() - p.cwiseAbs()).minCoeff();
      case ShapeType::Sphere:
        return s_.radius - p.norm();
      case ShapeType::Capsule: {
        Vec3d q = p;
        q[s_.axis] -= std::clamp(p[s_.axis], -double(s_.halfHeight), double(s_.halfHeight));
        return s_.radius - q.norm();
      }
      case ShapeType::Cylinder:
        return std::min(s_.halfHeight - std::fabs(p[s_.axis]), s_.radius - radial(p));
      case ShapeType::Cone: {
        // Exact: the distance in the (radial, axial) half-plane to the base edge and the side
        // of the generating triangle (0,-h), (r,-h), (0,h).
        const double a = p[s_.axis], h = s_.halfHeight, r = s_.radius, rho = radial(p);
        const double side = segmentDistance(rho, a, r, -h, 0.0, h);
        const double base = segmentDistance(rho, a, 0.0, -h, r, -h);
        const bool inside = a >= -h && rho <= r * (h - a) / (2.0 * h);
        return (inside ? std::min(side, base) : -std::min(side, base)) + s_.margin;
      }
      case ShapeType::ConvexHull: {
        double d = std::numeric_limits<double>::infinity();
        for (const Plane& pl : planes_) d = std::min(d, pl.d - pl.n.dot(p));
        return d + s_.margin;
      }
      case ShapeType::Compound: {
        double d = -std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < children_.size(); ++i) {
          const ShapeChild& c = s_.children[i];
          const Vec3d local = compoundToChild(c, p);
          d = std::max(d, children_[i].depth(local));
        }
        return d;
      }
      case ShapeType::TriangleMesh: {
        double d2 = std::numeric_limits<double>::infinity();
        for (const auto& t : s_.triangles) {
          const Vec3d q = pbd::detail::closestOnTriangle<Vec3d>(p, s_.points[t[0]].cast<double>(),
                                                                s_.points[t[1]].cast<double>(),
                                                                s_.points[t[2]].cast<double>());
          d2 = std::min(d2, (p - q).squaredNorm());
        }
        return windingNumber(p) > 0.5 ? std::sqrt(d2) : -std::sqrt(d2);
      }
    }
    return -std::numeric_limits<double>::infinity();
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

  // Distance from (x, y) to the segment (ax, ay)-(bx, by) in the plane.
  static double segmentDistance(double x, double y, double ax, double ay, double bx, double by) {
    const double ux = bx - ax, uy = by - ay;
    const double t = std::clamp(((x - ax) * ux + (y - ay) * uy) / (ux * ux + uy * uy), 0.0, 1.0);
    return std::hypot(x - ax - t * ux, y - ay - t * uy);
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
  if (int(c.smallFragments) > 1)
    fail("ClusterSettings.smallFragments has an unknown value ", int(c.smallFragments));
  if (!(std::isfinite(c.debrisLifetime) && c.debrisLifetime > 0.0f))
    fail("ClusterSettings.debrisLifetime must be finite and > 0, got ", c.debrisLifetime);
  const PreFracture& f = c.preFracture;
  if (!(std::isfinite(f.weakening) && f.weakening > 0.0f && f.weakening <= 1.0f))
    fail("ClusterSettings.preFracture.weakening must be in (0, 1], got ", f.weakening);
  for (std::size_t i = 0; i < f.seeds.size(); ++i)
    if (!f.seeds[i].allFinite())
      fail("ClusterSettings.preFracture.seeds[", i, "] must be finite, got (", f.seeds[i].x(), ", ",
           f.seeds[i].y(), ", ", f.seeds[i].z(), ")");
  if (f.enabled() && c.model == ClusterModel::ShapeMatching)
    fail(
        "ClusterSettings.preFracture needs links: model must be DistanceNetwork or Both, got "
        "ShapeMatching");
  if (f.enabled() && !c.breakable)
    fail("ClusterSettings.preFracture needs breakable links: breakable is false");
}

// Pre-fracture (ClusterSettings::preFracture): the piece of each lattice point (shape frame),
// by its nearest seed (ties: the lower seed). Seeds are the user's, or `pieces` of the points
// chosen by farthest point sampling from the point farthest from the centroid. Empty when off.
std::vector<std::uint32_t> preFracturePieces(const std::vector<Vec3d>& points, const PreFracture& f,
                                             std::vector<pbd::Vec3>& used) {
  std::vector<std::uint32_t> piece;
  if (!f.enabled() || points.empty()) return piece;
  std::vector<Vec3d> seeds;
  if (!f.seeds.empty()) {
    for (const pbd::Vec3& s : f.seeds) seeds.push_back(s.cast<double>());
  } else {
    const std::size_t k = std::min<std::size_t>(f.pieces, points.size());
    Vec3d mean = Vec3d::Zero();
    for (const Vec3d& p : points) mean += p;
    mean /= double(points.size());
    // dist[i]: squared distance of point i to the nearest chosen seed (to the centroid first).
    std::vector<double> dist(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) dist[i] = (points[i] - mean).squaredNorm();
    while (seeds.size() < k) {
      std::size_t far = 0;
      for (std::size_t i = 1; i < points.size(); ++i)
        if (dist[i] > dist[far]) far = i;
      seeds.push_back(points[far]);
      for (std::size_t i = 0; i < points.size(); ++i)
        dist[i] = seeds.size() == 1 ? (points[i] - points[far]).squaredNorm()
                                    : std::min(dist[i], (points[i] - points[far]).squaredNorm());
    }
  }
  for (const Vec3d& sd : seeds) used.push_back(sd.cast<float>());
  piece.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::uint32_t best = 0;
    double bestD = (points[i] - seeds[0]).squaredNorm();
    for (std::size_t s = 1; s < seeds.size(); ++s) {
      const double d = (points[i] - seeds[s]).squaredNorm();
      if (d < bestD) {
        bestD = d;
        best = std::uint32_t(s);
      }
    }
    piece[i] = best;
  }
  return piece;
}

struct Lattice {
  Eigen::Vector3i n = Eigen::Vector3i::Zero();  // nodes per axis
  std::vector<Vec3d> points;
  std::vector<Eigen::Vector3i> cells;
};

// True when the lattice is a usable three-dimensional sample: enough points for the 10 moment
// equations, two layers in every direction, and a non-degenerate spread.
bool solidSample(const Lattice& lat) {
  if (lat.points.size() < 10) return false;
  Eigen::Vector3i minC = lat.cells[0], maxC = lat.cells[0];
  for (const auto& c : lat.cells) {
    minC = minC.cwiseMin(c);
    maxC = maxC.cwiseMax(c);
  }
  if (((maxC - minC).array() < 1).any()) return false;
  Vec3d mean = Vec3d::Zero();
  for (const Vec3d& p : lat.points) mean += p;
  mean /= double(lat.points.size());
  Mat3d s = Mat3d::Zero();
  for (const Vec3d& p : lat.points) s += (p - mean) * (p - mean).transpose();
  const Vec3d ev = Eigen::SelfAdjointEigenSolver<Mat3d>(s).eigenvalues();
  return ev[0] > 1e-8 * ev[2];
}

void checkBudget(double cells, std::size_t kept, const ShapeDesc& shape, double r,
                 const ClusterSettings& settings) {
  if (cells > 8.0 * settings.maxParticles + 64.0)
    fail("Sampling ", toString(shape.type), " with ClusterSettings.particleRadius ", r,
         " m needs a lattice of ", cells, " cells, more than 8 x ClusterSettings.maxParticles ",
         settings.maxParticles);
  if (kept > settings.maxParticles)
    fail("Sampling ", toString(shape.type), " with ClusterSettings.particleRadius ", r, " m needs ",
         kept, " particles > ClusterSettings.maxParticles ", settings.maxParticles);
}

// Refines a lattice from n nodes per axis (at most five levels, `refined(n)` the next level's
// counts) until the nodes `keep` accepts are a solid sample; `level(n)` gives the node position
// function (i, j, k) -> point of a level. True with that sample in `lat`, false when no level
// within the budget gives one.
template <class Refined, class Level, class Keep>
bool refineLattice(Lattice& lat, Eigen::Vector3i n, const ShapeDesc& shape, double r,
                   const ClusterSettings& settings, Refined refined, Level level, Keep keep) {
  for (int refine = 0; refine < 5; ++refine, n = refined(n)) {
    const double cells = double(n[0]) * n[1] * n[2];
    if (refine > 0 && cells > 8.0 * settings.maxParticles + 64.0) break;
    checkBudget(cells, 0, shape, r, settings);
    lat.n = n;
    lat.points.clear();
    lat.cells.clear();
    const auto node = level(n);
    for (int i = 0; i < n[0]; ++i)
      for (int j = 0; j < n[1]; ++j)
        for (int k = 0; k < n[2]; ++k) {
          const Vec3d p = node(i, j, k);
          if (keep(p)) {
            lat.points.push_back(p);
            lat.cells.emplace_back(i, j, k);
          }
        }
    checkBudget(cells, lat.points.size(), shape, r, settings);
    if (solidSample(lat)) return true;
  }
  return false;
}

// Nodes from lo + r to hi - r of the collision bounds (spacing <= 2r), kept where the core
// contains them and they lie at least r below the collision surface. Refined (spacing halved)
// while the kept nodes are not a solid sample (cone tips, thin children). Empty when the shape
// is thinner than 2r along an axis or no refinement gives a solid sample.
Lattice insetLattice(const ShapeDesc& shape, const PreparedShape& prepared, double r,
                     const ClusterSettings& settings) {
  const pbd::Aabb box = localBounds(shape);
  const Vec3d lo = box.min.cast<double>() + Vec3d::Constant(r);
  const Vec3d w = (box.max - box.min).cast<double>() - Vec3d::Constant(2.0 * r);
  Lattice lat;
  if (!(w.minCoeff() > 1e-6 * r)) return lat;
  const double tol =
      1e-9 * std::max(1.0, double(box.max.cwiseAbs().cwiseMax(box.min.cwiseAbs()).maxCoeff()));
  Eigen::Vector3i n;
  for (int k = 0; k < 3; ++k) n[k] = std::max(2, int(std::ceil(w[k] / (2.0 * r) - 1e-6)) + 1);
  const auto halved = [](const Eigen::Vector3i& m) -> Eigen::Vector3i {
    return 2 * m - Eigen::Vector3i::Ones();
  };
  const auto level = [&](const Eigen::Vector3i& m) {
    const Vec3d step = w.cwiseQuotient((m - Eigen::Vector3i::Ones()).cast<double>());
    return [&lo, step](int i, int j, int k) -> Vec3d {
      return lo + Vec3d(i, j, k).cwiseProduct(step);
    };
  };
  const auto keep = [&](const Vec3d& p) {
    return prepared.contains(p) && prepared.depth(p) >= r - tol;
  };
  if (refineLattice(lat, n, shape, r, settings, halved, level, keep)) return lat;
  return {};
}

// The cell-centred lattice of the core bounds (spacing ~2r, at least two cells per axis),
// refined while it is not a solid sample: for shapes too thin for an inset lattice.
Lattice coreLattice(const ShapeDesc& shape, const PreparedShape& prepared, double r,
                    const ClusterSettings& settings) {
  const pbd::Aabb box = coreBounds(shape);
  const Vec3d lo = box.min.cast<double>(), ext = (box.max - box.min).cast<double>();
  Lattice lat;
  Eigen::Vector3i n;
  for (int k = 0; k < 3; ++k) n[k] = std::max(2, int(std::lround(ext[k] / (2.0 * r))));
  const auto doubled = [](const Eigen::Vector3i& m) -> Eigen::Vector3i { return 2 * m; };
  const auto level = [&](const Eigen::Vector3i& m) {
    return [&lo, &ext, m](int i, int j, int k) -> Vec3d {
      return lo + Vec3d((i + 0.5) / m[0], (j + 0.5) / m[1], (k + 0.5) / m[2]).cwiseProduct(ext);
    };
  };
  const auto keep = [&](const Vec3d& p) { return prepared.contains(p); };
  if (refineLattice(lat, n, shape, r, settings, doubled, level, keep)) return lat;
  fail("ShapeDesc(", toString(shape.type), ") is too thin for ClusterSettings.particleRadius ", r,
       " m: the sample does not span two layers in every direction");
}

// The moment equations: sum_i m_i phi(q_i) = target, with phi the 10 monomials of degree <= 2
// of the positions scaled to O(1), and masses normalised to a unit total.
using Vec10 = Eigen::Matrix<double, 10, 1>;
using Mat10 = Eigen::Matrix<double, 10, 10>;

Vec10 phi(const Vec3d& q) {
  Vec10 f;
  f << 1.0, q.x(), q.y(), q.z(), q.x() * q.x(), q.y() * q.y(), q.z() * q.z(), q.x() * q.y(),
      q.x() * q.z(), q.y() * q.z();
  return f;
}

// Pseudo-inverse solve of a symmetric positive semi-definite system (a lattice with only two
// layers along an axis makes the monomials dependent: x^2 is then affine in x).
Vec10 solvePsd(const Mat10& a, const Vec10& b) {
  const Eigen::SelfAdjointEigenSolver<Mat10> es(a);
  const Vec10& ev = es.eigenvalues();
  const double cut = 1e-13 * std::max(ev.cwiseAbs().maxCoeff(), 1e-300);
  Vec10 y = es.eigenvectors().transpose() * b;
  for (int k = 0; k < 10; ++k) y[k] = ev[k] > cut ? y[k] / ev[k] : 0.0;
  return es.eigenvectors() * y;
}

// Masses normalised to sum 1, each >= 1e-3 of the mean, meeting the moments to 1e-10;
// empty when no such masses were found. Quadratic first, then maximum entropy.
struct MassSolution {
  std::vector<double> m;
  SamplingPath path = SamplingPath::MomentMatchedMasses;
};

bool acceptable(const std::vector<double>& m, const std::vector<Vec3d>& q, const Vec10& target) {
  const double floor = 1e-3 / double(m.size());
  Vec10 sum = Vec10::Zero();
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (!(m[i] >= floor)) return false;
    sum += m[i] * phi(q[i]);
  }
  return (sum - target).cwiseAbs().maxCoeff() <= 1e-10;
}

MassSolution solveMasses(const std::vector<Vec3d>& q, const Vec10& target) {
  const std::size_t n = q.size();
  MassSolution out;
  // m_i = c.phi(q_i): the Gram system sum_i phi_i phi_i^T c = target (m0 = c_0, m0 d = c_1..3,
  // m0 A = the quadratic coefficients).
  Mat10 g = Mat10::Zero();
  for (const Vec3d& p : q) {
    const Vec10 f = phi(p);
    g.selfadjointView<Eigen::Lower>().rankUpdate(f);
  }
  g = g.selfadjointView<Eigen::Lower>();
  const Vec10 c = solvePsd(g, target);
  std::vector<double> m(n);
  for (std::size_t i = 0; i < n; ++i) m[i] = c.dot(phi(q[i]));
  if (acceptable(m, q, target)) {
    out.m = std::move(m);
    out.path = SamplingPath::MomentMatchedMasses;
    return out;
  }
  // m_i = exp(c.phi(q_i)) / n: Newton on the convex dual F(c) = sum_i m_i(c) - c.target, whose
  // gradient is the moment residual; it has a minimiser exactly when positive masses exist.
  Vec10 lambda = Vec10::Zero();
  auto masses = [&](const Vec10& l, std::vector<double>& mm) {
    double f = -l.dot(target);
    for (std::size_t i = 0; i < n; ++i) {
      const double e = l.dot(phi(q[i]));
      if (!(e < 300.0)) return std::numeric_limits<double>::infinity();
      mm[i] = std::exp(e) / double(n);
      f += mm[i];
    }
    return f;
  };
  // If positive masses p meeting the moments exist, Fenchel-Young (e^e / n >= p e - p ln(n p) + p
  // for each point) gives F(c) >= 1 - KL(p || uniform) >= 1 - ln n for every c. F below that
  // proves there are none: stop instead of following F down for the remaining iterations (an
  // infeasible lattice of 10^4 points took 200 iterations and ~10^3 evaluations of F).
  const double infeasible = 1.0 - std::log(double(n)) - 1e-6;
  std::vector<double> trial(n);
  double f = masses(lambda, m);
  for (int it = 0; it < 200; ++it) {
    Vec10 grad = -target;
    Mat10 h = Mat10::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec10 fi = phi(q[i]);
      grad += m[i] * fi;
      h.selfadjointView<Eigen::Lower>().rankUpdate(fi, m[i]);
    }
    const double gnorm = grad.cwiseAbs().maxCoeff();
    if (gnorm <= 1e-13) break;
    h = h.selfadjointView<Eigen::Lower>();
    const Vec10 step = -solvePsd(h, grad);
    const double slope = grad.dot(step);
    if (!(slope < 0)) break;
    // Close to the minimum the decrease (~|grad|^2) drowns in the rounding of F: take the full
    // Newton step there (quadratic convergence); otherwise backtrack (Armijo).
    double s = 1.0, ft = masses(lambda + step, trial);
    if (gnorm > 1e-6)
      for (int k = 0; k < 60 && !(ft <= f + 1e-4 * s * slope); ++k) {
        s *= 0.5;
        ft = masses(lambda + s * step, trial);
      }
    if (!(ft <= f + 1e-4 * s * slope) && gnorm > 1e-6) break;  // no descent
    if (!std::isfinite(ft) || ft < infeasible) break;  // below F's floor: no positive masses
    lambda += s * step;
    f = ft;
    m.swap(trial);
  }
  if (acceptable(m, q, target)) {
    out.m = std::move(m);
    out.path = SamplingPath::PositiveMasses;
  }
  return out;
}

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

  const pbd::Aabb core = coreBounds(shape);
  const double halfMax = 0.5 * (core.max - core.min).cast<double>().maxCoeff();
  if (halfMax < settings.particleRadius)
    fail("ShapeDesc(", toString(shape.type), ") is smaller than one particle: largest half extent ",
         halfMax, " m < ClusterSettings.particleRadius ", settings.particleRadius, " m");

  const PreparedShape prepared(shape);
  // Target moments, positions scaled by the largest half extent so the monomials are O(1).
  // Second moment S* = tr(I)/2 Id - I (diagonal); its entries are >= 0 exactly when the inertia
  // satisfies the triangle inequality (validated above; clamp the rounding).
  const double scale = halfMax;
  const Vec3d ib = mass.inertia.cast<double>();
  const Vec3d second = (Vec3d::Constant(0.5 * ib.sum()) - ib).cwiseMax(0.0);
  Vec10 target = Vec10::Zero();
  target[0] = 1.0;
  target.segment<3>(4) = second / (double(mass.mass) * scale * scale);

  // The radius: the requested one, or the largest of r 0.85^k (k <= kRadiusSteps) whose inset
  // lattice meets the moments with positive masses. With every sphere inside, a particle's
  // centre lies at least r below the surface, which bounds the second moment the sample can
  // reach: a box of half thickness a needs r < (1 - 1/sqrt(3)) a ~ 0.42 a (a 0.2 m brick with
  // 5 cm particles cannot match its inertia across its thickness). Without the smaller radius
  // the sampling falls back to the blended map, whose spheres cross the surface (7.7 mm for
  // that brick): touching bodies then start overlapping and push each other apart.
  constexpr int kRadiusSteps = 6;
  double r = settings.particleRadius;
  Lattice lat = insetLattice(shape, prepared, r, settings);
  std::vector<Vec3d> q;
  MassSolution sol;
  auto placeEqual = [&](const Lattice& l) {
    q.resize(l.points.size());
    for (std::size_t i = 0; i < l.points.size(); ++i) q[i] = l.points[i] / scale;
  };
  if (!lat.points.empty()) {
    placeEqual(lat);
    sol = solveMasses(q, target);
    for (int k = 1; k <= kRadiusSteps && sol.m.empty(); ++k) {
      const double rk = settings.particleRadius * std::pow(0.85, k);
      Lattice finer = insetLattice(shape, prepared, rk, settings);
      if (finer.points.empty()) break;
      placeEqual(finer);
      MassSolution trial = solveMasses(q, target);
      if (trial.m.empty()) continue;
      lat = std::move(finer);
      r = rk;
      sol = std::move(trial);
    }
  }
  if (lat.points.empty()) lat = coreLattice(shape, prepared, r, settings);
  const std::size_t count = lat.points.size();

  // The inertia map of the equal-mass lattice about its centroid (the blend's end point).
  Vec3d mean = Vec3d::Zero();
  for (const Vec3d& p : lat.points) mean += p;
  mean /= double(count);
  Mat3d s = Mat3d::Zero();
  for (const Vec3d& p : lat.points) s += (p - mean) * (p - mean).transpose() / double(count);
  const Eigen::SelfAdjointEigenSolver<Mat3d> es(s);
  const Mat3d sInvSqrt = es.eigenvectors() *
                         es.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() *
                         es.eigenvectors().transpose();
  const Mat3d tmap = (second / double(mass.mass)).cwiseSqrt().asDiagonal() * sInvSqrt;

  // Positions for blend b: ((1 - b) Id + b T) p - b T mean, scaled.
  q.resize(count);
  auto place = [&](double b) {
    const Mat3d m = (1.0 - b) * Mat3d::Identity() + b * tmap;
    const Vec3d shift = -b * (tmap * mean);
    for (std::size_t i = 0; i < count; ++i) q[i] = (m * lat.points[i] + shift) / scale;
  };
  double blend = 0.0;
  place(0.0);
  if (sol.m.empty()) sol = solveMasses(q, target);
  if (sol.m.empty()) {
    // The smallest blend with positive masses, by bisection (b = 1, the inertia map with equal
    // masses, always has them).
    double lo = 0.0, hi = 1.0;
    place(1.0);
    MassSolution best = solveMasses(q, target);
    if (best.m.empty()) best.m.assign(count, 1.0 / double(count));
    for (int it = 0; it < 12; ++it) {
      const double mid = 0.5 * (lo + hi);
      place(mid);
      MassSolution trial = solveMasses(q, target);
      if (trial.m.empty()) {
        lo = mid;
      } else {
        hi = mid;
        best = std::move(trial);
      }
    }
    blend = hi;
    place(blend);
    sol = std::move(best);
    sol.path = SamplingPath::BlendedMap;
  }

  auto t = std::make_shared<ClusterTemplate>();
  t->shape = shape;
  t->massProperties = mass;
  t->settings = settings;
  t->settings.particleRadius = float(r);
  t->samplingPath = sol.path;
  t->mapBlend = float(blend);
  t->inertiaMap = ((1.0 - blend) * Mat3d::Identity() + blend * tmap).cast<float>();
  t->samplingShift = (-blend * (tmap * mean)).cast<float>();
  t->masses.resize(count);
  t->restOffsets.resize(count);
  double overshoot = 0.0;
  for (std::size_t i = 0; i < count; ++i) {
    t->masses[i] = float(double(mass.mass) * sol.m[i]);
    t->restOffsets[i] = (q[i] * scale).cast<float>();
    overshoot = std::max(overshoot, r - prepared.depth(t->restOffsets[i].cast<double>()));
  }
  t->surfaceOvershoot = float(overshoot);
  t->pieces = preFracturePieces(lat.points, settings.preFracture, t->pieceSeeds);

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
        t->links.push_back({std::uint32_t(i), std::uint32_t(j),
                            (t->restOffsets[i] - t->restOffsets[j]).norm(),
                            !t->pieces.empty() && t->pieces[i] != t->pieces[std::size_t(j)]});
      }
  }
  return t;
}

}  // namespace chimera::bridge
