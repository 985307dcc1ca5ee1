// Stage 6: the switching policies (impact, rest, fracture, region of interest, budget).
#include "world_impl.h"

#include <algorithm>
#include <cmath>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::finite;
using detail::fromBt;

// ---- 6. policies ----------------------------------------------------------------------------

void HybridWorld::Impl::stagePolicies() {
  // Every cluster's body frame, warm-started from the last step (the renderer's transform and
  // the rest policy's reference).
  for (std::uint32_t k : particleBodies) {
    Body& b = bodies[k];
    ++b.policy.framesInRep;
    b.particle.bounds = particles.bounds(b.particle.group);  // the spatial queries' culling
    try {
      bridge::FitOptions fit;
      fit.warmStart = b.particle.pose.orientation;
      fit.maxIterations = 8;
      b.particle.pose =
          bridge::fitCluster(*b.cluster, particles.positions(b.particle.group), fit).pose;
    } catch (const Error&) {
      // Non-finite (quarantined) cluster: keep the last pose.
    }
  }
  if (impactBodies > 0) policyImpact();
  policyRest();
  if (particleReport != nullptr) {
    for (const pbd::BrokenLink& l : particleReport->brokenLinks) {
      for (std::uint32_t k : particleBodies) {
        Body& b = bodies[k];
        if (!(b.particle.group == l.group)) continue;
        if (b.def.policies.fracture.enabled && !b.pending.fracture) {
          b.pending.fracture = true;
          pendingFractures.push_back(k);
        }
        break;
      }
    }
  }
  if (roiBodies > 0) policyRegions();
  if (particles.particleCount() > settings.particleBudget) policyBudget();
}

void HybridWorld::Impl::policyImpact() {
  const int n = dispatcher->getNumManifolds();
  for (int m = 0; m < n; ++m) {
    const btPersistentManifold* mf = dispatcher->getManifoldByIndexInternal(m);
    float largest = 0.0f;
    for (int c = 0; c < mf->getNumContacts(); ++c)
      largest = std::max(largest, mf->getContactPoint(c).getAppliedImpulse());
    for (const btCollisionObject* o : {mf->getBody0(), mf->getBody1()}) {
      const int i = o->getUserIndex();
      if (i < 0) continue;
      Body& b = bodies[std::size_t(i)];
      if (!b.alive || b.rep != Representation::Rigid || !b.def.policies.impact.enabled) continue;
      if (largest > b.def.policies.impact.threshold && b.cluster && b.proxy.ropePins == 0)
        queueSwitch(std::uint32_t(i), Representation::Particles, SwitchCause::Impact);
    }
  }
  // Impacts of particles on rigid bodies, through their proxies (not of a proxy a joint pins:
  // its impulse holds the joint's pull, which is no impact).
  for (std::uint32_t i : proxied) {
    Body& b = bodies[i];
    if (b.alive && b.def.policies.impact.enabled && b.cluster && b.proxy.ropePins == 0 &&
        b.proxy.jointPins == 0 && b.proxy.impulse > b.def.policies.impact.threshold)
      queueSwitch(i, Representation::Particles, SwitchCause::Impact);
  }
}

void HybridWorld::Impl::policyRest() {
  for (std::uint32_t k : particleBodies) {
    Body& b = bodies[k];
    const RestPolicy& rp = b.def.policies.rest;
    if (!rp.enabled) continue;
    // Rigidity of the cluster against its rigid fit: residual of positions, and of velocities
    // against the rigid field V + omega x r (the strain rate).
    const bridge::ClusterTemplate& t = *b.cluster;
    const std::span<const Vec3> x = particles.positions(b.particle.group);
    const std::span<const Vec3> v = particles.velocities(b.particle.group);
    const float m = particles.mass(b.particle.group);
    const Vec3 c = b.particle.pose.position;
    const Eigen::Matrix3f r = b.particle.pose.orientation.toRotationMatrix();
    const Vec3 vel = particles.linearMomentum(b.particle.group) / m;
    const Vec3 omega = particleAngularVelocity(b);
    double residual = 0.0, strain = 0.0;
    float speed = 0.0f;
    for (std::size_t i = 0; i < x.size(); ++i) {
      residual += t.masses[i] * (x[i] - (c + r * t.restOffsets[i])).squaredNorm();
      strain += t.masses[i] * (v[i] - vel - omega.cross(x[i] - c)).squaredNorm();
      speed = std::max(speed, v[i].squaredNorm());
    }
    const float rms = float(std::sqrt(residual / m));
    const float rate = float(std::sqrt(strain / m));
    speed = std::sqrt(speed);
    // Hysteresis (Mercier-Aubin et al. 2022): count below the thresholds, reset above twice
    // them, hold in between.
    // A cracked body (a broken link) or a distance network of hard links is judged by its
    // motion only: it comes to rest in the shape its cracks or slack left, which is no longer
    // its template's, and turns rigid in that shape (toRigid; hybrid/README.md, "Cracked
    // bodies").
    const bool keeps = keepsItsShape(b);
    const bool shapeHolds = rms < rp.residual || keeps;
    const bool shapeLost = rms > 2.0f * rp.residual && !keeps;
    const bool below = shapeHolds && rate < rp.strainRate && speed < rp.speed;
    const bool above = shapeLost || rate > 2.0f * rp.strainRate || speed > 2.0f * rp.speed;
    if (below)
      ++b.policy.restFrames;
    else if (above)
      b.policy.restFrames = 0;
    if (b.policy.restFrames >= rp.frames && b.policy.framesInRep >= std::uint64_t(rp.frames))
      queueSwitch(k, Representation::Rigid, SwitchCause::Rest);
  }
}

void HybridWorld::Impl::policyRegions() {
  for (std::uint32_t i = 0; i < bodies.size(); ++i) {
    Body& b = bodies[i];
    if (!b.alive || !b.def.policies.regionOfInterest || !b.cluster || b.proxy.ropePins > 0)
      continue;
    const Vec3 c = b.rep == Representation::Rigid ? fromBt(b.rigid.body->getCenterOfMassPosition())
                                                  : b.particle.pose.position;
    bool inside = false;
    for (const Aabb& box : roiBoxes)
      inside =
          inside || ((c.array() >= box.min.array()).all() && (c.array() <= box.max.array()).all());
    for (std::size_t s = 0; s < roiCentres.size() && !inside; ++s)
      inside = (c - roiCentres[s]).norm() <= roiRadii[s];
    const Representation want = inside ? Representation::Particles : Representation::Rigid;
    if (want != b.rep || b.pending.queued) queueSwitch(i, want, SwitchCause::RegionOfInterest);
  }
}

void HybridWorld::Impl::policyBudget() {
  // The clusters least worth keeping (lowest kinetic energy; ties: lowest index) turn rigid
  // until the particles that remain fit the budget.
  ranking.clear();
  std::uint64_t live = particles.particleCount();
  for (std::uint32_t k : particleBodies) {
    const Body& b = bodies[k];
    if (b.pending.queued && b.pending.to == Representation::Rigid) {
      live -= b.cluster->size();
      continue;
    }
    if (b.def.policies.budget) ranking.emplace_back(particles.kineticEnergy(b.particle.group), k);
  }
  std::sort(ranking.begin(), ranking.end());
  for (const auto& [energy, k] : ranking) {
    if (live <= settings.particleBudget) break;
    queueSwitch(k, Representation::Rigid, SwitchCause::Budget);
    live -= bodies[k].cluster->size();
  }
}

void HybridWorld::setRegionsOfInterest(std::span<const Aabb> boxes,
                                       std::span<const Vec3> sphereCentres,
                                       std::span<const float> sphereRadii) {
  if (sphereCentres.size() != sphereRadii.size())
    fail("setRegionsOfInterest: ", sphereCentres.size(), " sphere centres but ", sphereRadii.size(),
         " radii");
  for (std::size_t i = 0; i < boxes.size(); ++i)
    if (!finite(boxes[i].min) || !finite(boxes[i].max) || boxes[i].empty())
      fail("setRegionsOfInterest: boxes[", i, "] is empty or not finite");
  for (std::size_t i = 0; i < sphereCentres.size(); ++i)
    if (!finite(sphereCentres[i]) || !std::isfinite(sphereRadii[i]) || !(sphereRadii[i] > 0.0f))
      fail("setRegionsOfInterest: sphere ", i, " (radius ", sphereRadii[i],
           ") must be finite with a radius > 0");
  impl_->roiBoxes.assign(boxes.begin(), boxes.end());
  impl_->roiCentres.assign(sphereCentres.begin(), sphereCentres.end());
  impl_->roiRadii.assign(sphereRadii.begin(), sphereRadii.end());
}

}  // namespace chimera
