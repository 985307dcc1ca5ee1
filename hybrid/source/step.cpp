// HybridWorld::step: the seven stages of DESIGN.md, one function each, each timed. Structural
// changes (switches, fractures) happen in stage 1 only; the later stages read and queue.
#include "world_impl.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace chimera {

using detail::Body;
using detail::fromBt;

namespace {

bool overlap(const Aabb& a, const Aabb& b) {
  return (a.min.array() <= b.max.array()).all() && (b.min.array() <= a.max.array()).all();
}

Aabb inflate(Aabb a, float by) {
  a.min.array() -= by;
  a.max.array() += by;
  return a;
}

float maxSpeed(std::span<const Vec3> v) {
  float s = 0.0f;
  for (const Vec3& u : v) s = std::max(s, u.squaredNorm());
  return std::sqrt(s);
}

}  // namespace

// ---- 1. commands ----------------------------------------------------------------------------

void HybridWorld::Impl::stageCommands() {
  switchEvents.clear();
  fractureEvents.clear();
  quarantined.clear();
  // Fractures first (they destroy their parent), then switches, each in ascending body index.
  std::sort(pendingFractures.begin(), pendingFractures.end());
  for (std::size_t q = 0; q < pendingFractures.size(); ++q) {
    const std::uint32_t i = pendingFractures[q];
    if (!bodies[i].alive || !bodies[i].fracturePending) continue;
    bodies[i].fracturePending = false;
    if (bodies[i].rep == Representation::Particles) fracture(i);
  }
  pendingFractures.clear();
  std::sort(pendingSwitches.begin(), pendingSwitches.end());
  for (std::size_t q = 0; q < pendingSwitches.size(); ++q) {
    const std::uint32_t i = pendingSwitches[q];
    Body& b = bodies[i];
    if (!b.alive || !b.pending) continue;
    b.pending = false;
    if (b.pendingTo == b.rep) continue;
    if (b.pendingTo == Representation::Particles)
      toParticles(i, b.pendingCause);
    else
      toRigid(i, b.pendingCause);
  }
  pendingSwitches.clear();
}

// ---- 2. rigid step --------------------------------------------------------------------------

void HybridWorld::Impl::stageRigidStep() {
  if (anyForce) {
    for (Body& b : bodies) {
      if (!b.alive || b.rep != Representation::Rigid) continue;
      if (b.force.isZero(0.0f) && b.torque.isZero(0.0f)) continue;
      b.rigid->applyCentralForce(detail::bt(b.force));
      b.rigid->applyTorque(detail::bt(b.torque));
      b.rigid->activate(true);
      b.force.setZero();
      b.torque.setZero();
    }
  }
  // One Bullet step of exactly dt (no interpolation, no accumulator).
  world->stepSimulation(settings.fixedDt, 0);
}

// ---- 3. gather ------------------------------------------------------------------------------

void HybridWorld::Impl::stageGather() {
  proxied.clear();
  const float dt = settings.fixedDt;
  groupBounds.clear();
  for (std::uint32_t k : particleBodies) {
    const pbd::GroupHandle g = bodies[k].group;
    groupBounds.push_back(inflate(particles.bounds(g), maxSpeed(particles.velocities(g)) * dt +
                                                           settings.particles.contactMargin));
  }
  for (const detail::Rope& r : ropes)
    groupBounds.push_back(
        inflate(particles.bounds(r.group),
                maxSpeed(particles.velocities(r.group)) * dt + settings.particles.contactMargin));
  if (groupBounds.empty()) {
    // No particles: drop the proxies left from earlier steps (only a rope keeps one).
    for (Body& b : bodies)
      if (b.alive && b.proxy.isSet() && b.ropePins == 0) removeProxy(b);
    return;
  }
  for (std::uint32_t i = 0; i < bodies.size(); ++i) {
    Body& b = bodies[i];
    if (!b.alive || b.rep != Representation::Rigid) continue;
    bool needed = b.ropePins > 0;
    if (!needed) {
      btVector3 lo, hi;
      b.rigid->getAabb(lo, hi);
      const float travel = b.rigid->getLinearVelocity().length() * dt;
      const Aabb box = inflate({fromBt(lo), fromBt(hi)}, travel);
      for (const Aabb& gb : groupBounds)
        if (overlap(box, gb)) {
          needed = true;
          break;
        }
    }
    if (needed) {
      if (!ensureProxy(b).isSet()) continue;
      b.proxyIdle = 0;
    } else if (b.proxy.isSet()) {
      // Kept for a few steps (a body bouncing at a group's edge does not churn proxies), and
      // refreshed meanwhile so it never stands where the body no longer is.
      if (++b.proxyIdle > detail::kProxyIdleSteps) {
        removeProxy(b);
        continue;
      }
    } else {
      continue;
    }
    refreshProxy(b, dt);
    b.proxyUsed = true;
    proxied.push_back(i);
  }
}

// ---- 4. particle step -----------------------------------------------------------------------

void HybridWorld::Impl::stageParticleStep() {
  particleReport = nullptr;
  if (particles.particleCount() == 0) return;
  if (anyForce) {
    for (std::uint32_t k : particleBodies) {
      Body& b = bodies[k];
      if (b.force.isZero(0.0f) && b.torque.isZero(0.0f)) continue;
      applyParticleImpulse(b, settings.fixedDt * b.force, settings.fixedDt * b.torque);
      b.force.setZero();
      b.torque.setZero();
    }
  }
  anyForce = false;
  particleReport = &particles.step(settings.fixedDt);
}

// ---- 5. write back --------------------------------------------------------------------------

void HybridWorld::Impl::stageWriteBack() {
  for (std::uint32_t i : proxied) {
    Body& b = bodies[i];
    b.proxyUsed = false;
    b.proxyImpulse = 0.0f;
    if (particleReport == nullptr) continue;
    const pbd::ProxyImpulse imp = particles.rigidProxyImpulse(b.proxy);
    if (imp.linear.isZero(0.0f) && imp.angular.isZero(0.0f)) continue;
    if (!imp.linear.allFinite() || !imp.angular.allFinite()) continue;
    // Impulses only: the body's pose stays Bullet's (moving it to the proxy's end pose would
    // keep positions consistent for free bodies, but sinks bodies resting on clusters).
    b.rigid->applyCentralImpulse(detail::bt(imp.linear));
    b.rigid->applyTorqueImpulse(detail::bt(imp.angular));
    b.rigid->activate(true);
    b.proxyImpulse = imp.linear.norm();
  }
}

// ---- 6. policies ----------------------------------------------------------------------------

void HybridWorld::Impl::stagePolicies() {
  // Every cluster's body frame, warm-started from the last step (the renderer's transform and
  // the rest policy's reference).
  for (std::uint32_t k : particleBodies) {
    Body& b = bodies[k];
    ++b.framesInRep;
    try {
      bridge::FitOptions fit;
      fit.warmStart = b.pose.orientation;
      fit.maxIterations = 8;
      b.pose = bridge::fitCluster(*b.cluster, particles.positions(b.group), fit).pose;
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
        if (!(b.group == l.group)) continue;
        if (b.def.policies.fracture.enabled && !b.fracturePending) {
          b.fracturePending = true;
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
      if (largest > b.def.policies.impact.threshold && b.cluster && b.ropePins == 0)
        queueSwitch(std::uint32_t(i), Representation::Particles, SwitchCause::Impact);
    }
  }
  // Impacts of particles on rigid bodies, through their proxies.
  for (std::uint32_t i : proxied) {
    Body& b = bodies[i];
    if (b.alive && b.def.policies.impact.enabled && b.cluster && b.ropePins == 0 &&
        b.proxyImpulse > b.def.policies.impact.threshold)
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
    const std::span<const Vec3> x = particles.positions(b.group);
    const std::span<const Vec3> v = particles.velocities(b.group);
    const float m = particles.mass(b.group);
    const Vec3 c = b.pose.position;
    const Eigen::Matrix3f r = b.pose.orientation.toRotationMatrix();
    const Vec3 vel = particles.linearMomentum(b.group) / m;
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
    const bool below = rms < rp.residual && rate < rp.strainRate && speed < rp.speed;
    const bool above =
        rms > 2.0f * rp.residual || rate > 2.0f * rp.strainRate || speed > 2.0f * rp.speed;
    if (below)
      ++b.restFrames;
    else if (above)
      b.restFrames = 0;
    if (b.restFrames >= rp.frames && b.framesInRep >= std::uint64_t(rp.frames))
      queueSwitch(k, Representation::Rigid, SwitchCause::Rest);
  }
}

void HybridWorld::Impl::policyRegions() {
  for (std::uint32_t i = 0; i < bodies.size(); ++i) {
    Body& b = bodies[i];
    if (!b.alive || !b.def.policies.regionOfInterest || !b.cluster || b.ropePins > 0) continue;
    const Vec3 c = b.rep == Representation::Rigid ? fromBt(b.rigid->getCenterOfMassPosition())
                                                  : b.pose.position;
    bool inside = false;
    for (const Aabb& box : roiBoxes)
      inside =
          inside || ((c.array() >= box.min.array()).all() && (c.array() <= box.max.array()).all());
    for (std::size_t s = 0; s < roiCentres.size() && !inside; ++s)
      inside = (c - roiCentres[s]).norm() <= roiRadii[s];
    const Representation want = inside ? Representation::Particles : Representation::Rigid;
    if (want != b.rep || b.pending) queueSwitch(i, want, SwitchCause::RegionOfInterest);
  }
}

void HybridWorld::Impl::policyBudget() {
  // The clusters least worth keeping (lowest kinetic energy; ties: lowest index) turn rigid
  // until the particles that remain fit the budget.
  ranking.clear();
  std::uint64_t live = particles.particleCount();
  for (std::uint32_t k : particleBodies) {
    const Body& b = bodies[k];
    if (b.pending && b.pendingTo == Representation::Rigid) {
      live -= b.cluster->size();
      continue;
    }
    if (b.def.policies.budget) ranking.emplace_back(particles.kineticEnergy(b.group), k);
  }
  std::sort(ranking.begin(), ranking.end());
  for (const auto& [energy, k] : ranking) {
    if (live <= settings.particleBudget) break;
    queueSwitch(k, Representation::Rigid, SwitchCause::Budget);
    live -= bodies[k].cluster->size();
  }
}

// ---- 7. report ------------------------------------------------------------------------------

void HybridWorld::Impl::stageReport() {
  if (particleReport != nullptr) {
    for (const pbd::GroupHandle& g : particleReport->quarantined)
      for (std::uint32_t k : particleBodies)
        if (bodies[k].group == g) quarantined.push_back(idOf(k));
  }
  report.switches = switchEvents;
  report.fractures = fractureEvents;
  report.quarantined = quarantined;
  report.liveParticles = particles.particleCount();
  report.proxies = std::uint32_t(proxied.size());
}

// ---------------------------------------------------------------------------------------------

const HybridStepReport& HybridWorld::step() {
  using Clock = std::chrono::steady_clock;
  Impl& w = *impl_;
  StepProfile& p = w.report.profile;
  Clock::time_point t = Clock::now();
  const Clock::time_point start = t;
  auto lap = [&t](double& into) {
    const Clock::time_point now = Clock::now();
    into = std::chrono::duration<double, std::milli>(now - t).count();
    t = now;
  };
  w.stageCommands();
  lap(p.commands);
  w.stageRigidStep();
  lap(p.rigidStep);
  w.stageGather();
  lap(p.gather);
  w.stageParticleStep();
  lap(p.particleStep);
  w.stageWriteBack();
  lap(p.writeBack);
  w.stagePolicies();
  lap(p.policies);
  w.stageReport();
  lap(p.report);
  p.total = std::chrono::duration<double, std::milli>(t - start).count();
  ++w.steps;
  return w.report;
}

}  // namespace chimera
