// Rigid body <-> particle cluster (bridge/README.md, "Design", 2 and 3).
#include <chimera/bridge/conversion.h>

#include "mass_moments.h"

#include <chimera/pbd/projections.h>

namespace chimera::bridge {

using detail::fail;
using detail::Mat3d;

namespace {

void checkSizes(const ClusterTemplate& t, std::size_t nx, std::size_t nv, const char* fn) {
  if (t.size() < 2)
    fail(fn, ": the cluster has ", t.size(), " particle(s); a rigid body needs at least 2");
  if (nx != t.size()) fail(fn, ": positions has ", nx, " elements, the template ", t.size());
  if (nv != t.size()) fail(fn, ": velocities has ", nv, " elements, the template ", t.size());
}

void checkFinite(std::span<const Vec3> a, const char* what, const char* fn) {
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!a[i].allFinite()) fail(fn, ": ", what, "[", i, "] is not finite: ", detail::str(a[i]));
}

// Centre of mass and warm-started robust rotation of the cluster against its rest offsets.
struct Fit {
  Vec3d com;
  Quat rotation;
  int iterations;
};
Fit fit(const ClusterTemplate& t, std::span<const Vec3> x, const FitOptions& o) {
  if (o.maxIterations < 1) fail("FitOptions.maxIterations must be >= 1, got ", o.maxIterations);
  if (!o.warmStart.coeffs().allFinite() || !(o.warmStart.norm() > 0.5f))
    fail("FitOptions.warmStart must be a finite unit quaternion, got norm ", o.warmStart.norm());
  double m = 0;
  Vec3d mx = Vec3d::Zero();
  for (std::size_t i = 0; i < x.size(); ++i) {
    m += t.masses[i];
    mx += double(t.masses[i]) * x[i].cast<double>();
  }
  const Vec3d c = mx / m;
  Mat3d a = Mat3d::Zero();
  for (std::size_t i = 0; i < x.size(); ++i)
    a += double(t.masses[i]) * (x[i].cast<double>() - c) *
         t.restOffsets[i].cast<double>().transpose();
  // Scale A to O(1): the extraction is scale invariant, and float keeps its precision.
  const double norm = a.norm();
  if (norm > 0) a /= norm;
  Quat q = o.warmStart.normalized();
  const int it = pbd::extractRotation(a.cast<float>(), q, o.maxIterations);
  return {c, q, it};
}

double residual(const ClusterTemplate& t, std::span<const Vec3> x, const Vec3d& c, const Quat& q) {
  const Mat3d r = q.cast<double>().toRotationMatrix();
  double res = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    res += double(t.masses[i]) *
           (x[i].cast<double>() - c - r * t.restOffsets[i].cast<double>()).squaredNorm();
  return res;
}

double elastic(const ClusterTemplate& t, std::span<const Vec3> x) {
  const double alpha = t.settings.linkCompliance;
  if (t.links.empty() || !(alpha > 0) || t.settings.model == ClusterModel::ShapeMatching) return 0;
  double e = 0;
  for (const ClusterLink& l : t.links) {
    const double d = (x[l.a] - x[l.b]).cast<double>().norm() - l.restLength;
    e += 0.5 * d * d / alpha;
  }
  return e;
}

}  // namespace

void placeParticles(const ClusterTemplate& t, const RigidState& s, std::span<Vec3> x,
                    std::span<Vec3> v) {
  if (x.size() != t.size() || v.size() != t.size())
    fail("placeParticles: x and v need ", t.size(), " elements, got ", x.size(), " and ", v.size());
  const Mat3 r = s.orientation.normalized().toRotationMatrix();
  for (std::size_t i = 0; i < t.size(); ++i) {
    const Vec3 ri = r * t.restOffsets[i];
    x[i] = s.position + ri;
    v[i] = s.linearVelocity + s.angularVelocity.cross(ri);
  }
}

pbd::GroupDef rigidToCluster(const ClusterTemplate& t, const RigidState& s,
                             ConversionReport* report) {
  validate(s);
  if (t.size() < 2) fail("rigidToCluster: the template has ", t.size(), " particle(s)");
  pbd::GroupDef g;
  g.material = t.settings.material;
  g.particles.resize(t.size());
  std::vector<Vec3> x(t.size()), v(t.size());
  placeParticles(t, s, x, v);
  for (std::size_t i = 0; i < t.size(); ++i)
    g.particles[i] = {x[i], v[i], t.masses[i], t.settings.particleRadius, false};
  if (t.settings.model != ClusterModel::DistanceNetwork)
    g.shapeMatches.push_back({{}, t.settings.shapeMatchStiffness});
  if (t.settings.model != ClusterModel::ShapeMatching) {
    const float inf = std::numeric_limits<float>::infinity();
    g.distances.reserve(t.links.size());
    for (const ClusterLink& l : t.links) {
      pbd::DistanceDef d;
      d.a = l.a;
      d.b = l.b;
      d.restLength = l.restLength;
      d.compliance = t.settings.linkCompliance;
      // Links across pre-fracture pieces break at PreFracture::weakening of the limits.
      const float weak = l.acrossPieces ? t.settings.preFracture.weakening : 1.0f;
      d.breakForce = t.settings.breakable ? weak * t.settings.breakForce : inf;
      d.breakStrain = t.settings.breakable ? weak * t.settings.breakStrain : inf;
      g.distances.push_back(d);
    }
  }
  if (report) {
    const auto sums = detail::particleSums(x, v, t.masses);
    *report = {};
    report->linearMomentumBefore = s.linearMomentum();
    report->angularMomentumBefore = s.angularMomentum();
    report->kineticEnergyBefore = s.kineticEnergy();
    report->linearMomentumAfter = sums.momentum;
    report->angularMomentumAfter = sums.angularMomentum;
    report->kineticEnergyAfter = sums.kineticEnergy;
    report->deformationEnergy = report->kineticEnergyBefore - report->kineticEnergyAfter;
  }
  return g;
}

ClusterFit fitCluster(const ClusterTemplate& t, std::span<const Vec3> x, const FitOptions& o) {
  checkSizes(t, x.size(), x.size(), "fitCluster");
  checkFinite(x, "positions", "fitCluster");
  const Fit f = fit(t, x, o);
  return {{f.com.cast<float>(), f.rotation}, f.iterations};
}

RigidConversion clusterToRigid(const ClusterTemplate& t, std::span<const Vec3> x,
                               std::span<const Vec3> v, const FitOptions& o) {
  checkSizes(t, x.size(), v.size(), "clusterToRigid");
  checkFinite(x, "positions", "clusterToRigid");
  checkFinite(v, "velocities", "clusterToRigid");
  const Fit f = fit(t, x, o);
  const auto sums = detail::particleSums(x, v, t.masses);

  RigidConversion out;
  RigidState& s = out.state;
  s.mass = float(sums.mass);
  s.inertia = t.massProperties.inertia;
  s.position = sums.com.cast<float>();
  s.orientation = f.rotation;
  s.linearVelocity = (sums.momentum / sums.mass).cast<float>();
  // omega = I^-1 L with I = R I_b R^T: the angular momentum is carried over exactly.
  const Mat3d r = f.rotation.cast<double>().toRotationMatrix();
  const Vec3d omega =
      r * (r.transpose() * sums.angularMomentum).cwiseQuotient(s.inertia.cast<double>());
  s.angularVelocity = omega.cast<float>();

  ConversionReport& rep = out.report;
  detail::fillReport(rep, sums, s);
  rep.fitResidual = residual(t, x, f.com, f.rotation);
  rep.rmsFitDistance = std::sqrt(rep.fitResidual / sums.mass);
  rep.elasticEnergy = elastic(t, x);
  rep.rotationIterations = f.iterations;
  return out;
}

DentConversion keepDent(const ClusterTemplate& t, std::span<const Vec3> x, std::span<const Vec3> v,
                        const FitOptions& o) {
  checkSizes(t, x.size(), v.size(), "keepDent");
  checkFinite(x, "positions", "keepDent");
  checkFinite(v, "velocities", "keepDent");
  const Fit f = fit(t, x, o);
  const auto sums = detail::particleSums(x, v, t.masses);
  const Mat3d r = f.rotation.cast<double>().toRotationMatrix();

  // The deformed particles, expressed in the fitted body frame, are the new rest shape.
  std::vector<Vec3> local(t.size());
  Mat3d second = Mat3d::Zero();
  for (std::size_t i = 0; i < t.size(); ++i) {
    const Vec3d q = r.transpose() * (x[i].cast<double>() - sums.com);
    local[i] = q.cast<float>();
    second += double(t.masses[i]) * q * q.transpose();
  }
  const Vec3d spread = Eigen::SelfAdjointEigenSolver<Mat3d>(second).eigenvalues();
  if (!(spread[0] > 1e-8 * spread[2]))
    fail("keepDent: the deformed particles are coplanar or collinear (second moments ",
         spread.transpose(), " kg m^2): no solid dent shape; snap back instead");
  const detail::Principal p = detail::principal(second.trace() * Mat3d::Identity() - second);

  auto nt = std::make_shared<ClusterTemplate>();
  nt->settings = t.settings;
  nt->masses = t.masses;
  nt->restOffsets.resize(t.size());
  for (std::size_t i = 0; i < t.size(); ++i)
    nt->restOffsets[i] = (p.axes.transpose() * local[i].cast<double>()).cast<float>();
  nt->massProperties = {float(sums.mass), p.moments.cast<float>()};
  nt->shape = ShapeDesc::convexHull(nt->restOffsets, t.settings.particleRadius);
  nt->links = t.links;
  for (ClusterLink& l : nt->links)
    l.restLength = (nt->restOffsets[l.a] - nt->restOffsets[l.b]).norm();

  DentConversion out;
  RigidState& s = out.state;
  s.mass = float(sums.mass);
  s.inertia = nt->massProperties.inertia;
  const Mat3d bodyToWorld = r * p.axes;
  s.orientation = Quat(bodyToWorld.cast<float>()).normalized();
  s.position = sums.com.cast<float>();
  s.linearVelocity = (sums.momentum / sums.mass).cast<float>();
  const Vec3d omega =
      bodyToWorld * (bodyToWorld.transpose() * sums.angularMomentum).cwiseQuotient(p.moments);
  s.angularVelocity = omega.cast<float>();

  ConversionReport& rep = out.report;
  detail::fillReport(rep, sums, s);
  rep.fitResidual = residual(t, x, sums.com, f.rotation);
  rep.rmsFitDistance = std::sqrt(rep.fitResidual / sums.mass);
  rep.elasticEnergy = 0;  // the deformation is kept: no strain is released
  rep.rotationIterations = f.iterations;
  out.cluster = std::move(nt);
  return out;
}

}  // namespace chimera::bridge
