// HybridWorld::step: the seven stages of DESIGN.md, one function each, each timed. Structural
// changes (switches, fractures) happen in stage 1 only; the later stages read and queue.
#include "world_impl.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace chimera {

using detail::Body;
using detail::fromBt;
using detail::inflate;
using detail::overlap;

namespace {

// The body's world inertia tensor R I_b R^T (Bullet's local inertia in its current pose).
Eigen::Matrix3f worldInertia(const Body& b) {
  const Eigen::Matrix3f r = detail::fromBt(b.rigid->getOrientation()).toRotationMatrix();
  return r * b.localInertia.asDiagonal() * r.transpose();
}

float maxSpeed(std::span<const Vec3> v) {
  float s = 0.0f;
  for (const Vec3& u : v) s = std::max(s, u.squaredNorm());
  return std::sqrt(s);
}

}  // namespace

// ---- 1. commands ----------------------------------------------------------------------------

void HybridWorld::Impl::stageCommands() {
  // The particle world's contact list refers to the layout of the last step: read the counts
  // of the bodies about to turn rigid before any group is added or removed.
  for (std::uint32_t i : pendingSwitches) {
    Body& b = bodies[i];
    b.contactsKnown = false;
    if (!b.alive || !b.pending || b.rep != Representation::Particles ||
        b.pendingTo != Representation::Rigid || b.framesInRep == 0 || layoutChanged)
      continue;
    b.lastContacts = particles.contactCount(b.group);
    b.contactsKnown = true;
  }
  layoutChanged = false;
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
  groupMass.clear();
  groupCentre.clear();
  for (std::uint32_t k : particleBodies) {
    groupMass.push_back(bodies[k].def.mass);
    groupCentre.push_back(particles.centerOfMass(bodies[k].group));
  }
  for (const detail::Rope& r : ropes) {
    groupMass.push_back(particles.mass(r.group));
    groupCentre.push_back(particles.centerOfMass(r.group));
  }
  const float g = settings.gravity.norm();
  const Vec3 up = g > 0.0f ? Vec3(-settings.gravity / g) : Vec3::Zero();
  for (const detail::Rope& r : ropes)
    groupBounds.push_back(
        inflate(particles.bounds(r.group),
                maxSpeed(particles.velocities(r.group)) * dt + settings.particles.contactMargin));
  if (groupBounds.empty() && proxyCount == 0) return;  // all rigid: nothing to gather
  for (std::uint32_t i = 0; i < bodies.size(); ++i) {
    Body& b = bodies[i];
    if (!b.alive || b.rep != Representation::Rigid || b.quarantined) continue;
    bool needed = b.ropePins > 0;
    float above = 0.0f;  // mass of the particle groups overlapping it from above
    Vec3 aboveCentre = Vec3::Zero();
    if (!groupBounds.empty()) {
      btVector3 lo, hi;
      b.rigid->getAabb(lo, hi);
      const float travel = b.rigid->getLinearVelocity().length() * dt;
      const Aabb box = inflate({fromBt(lo), fromBt(hi)}, travel);
      const float centre = up.dot(fromBt(b.rigid->getCenterOfMassPosition()));
      for (std::size_t k = 0; k < groupBounds.size(); ++k) {
        if (!overlap(box, groupBounds[k])) continue;
        needed = true;
        // The group's lowest point along `up` above the body's centre: it rests on the body
        // (or falls onto it), pushing it into whatever holds it.
        const Vec3 mid = 0.5f * (groupBounds[k].min + groupBounds[k].max);
        const Vec3 half = 0.5f * (groupBounds[k].max - groupBounds[k].min);
        if (up.dot(mid) - half.dot(up.cwiseAbs()) > centre) {
          above += groupMass[k];
          aboveCentre += groupMass[k] * groupCentre[k];
        }
      }
    }
    if (needed) {
      if (!ensureProxy(b).isSet()) continue;
      b.proxyIdle = 0;
      b.proxyParked = false;
    } else if (b.proxy.isSet() && !b.proxyParked) {
      // Kept for a few steps (a body bouncing at a group's edge does not churn proxies), and
      // refreshed meanwhile so it never stands where the body no longer is; then parked.
      if (++b.proxyIdle > detail::kProxyIdleSteps) {
        parkProxy(b);
        continue;
      }
    } else {
      if (b.proxyParked && ++b.proxyIdle > detail::kProxyParkedSteps) removeProxy(b);
      continue;
    }
    refreshProxy(b, dt);
    // Shock propagation (FleX, Macklin et al. 2014): a body Bullet holds up, with particles
    // resting on it from above, is heavier as the particles see it, so that they rest on it
    // instead of pushing it into its support within the particle step.
    float scale = 1.0f;
    if (above > 0.0f && supportedBody(i))
      scale = std::max(1.0f, settings.supportMassRatio * above * b.rigid->getInvMass());
    if (scale > 1.0f) b.loadCentre = aboveCentre / above;
    if (scale != b.proxyMassScale) {
      particles.setRigidProxyMassScale(b.proxy, scale);
      b.proxyMassScale = scale;
    }
    b.proxyUsed = true;
    proxied.push_back(i);
  }
}

// A body Bullet holds up: a contact (within the slop) whose normal points up (against gravity)
// into it from static geometry or from a body Bullet holds up, through stacks of any height.
// Computed for the whole world once per step, on the first question.
bool HybridWorld::Impl::supportedBody(std::uint32_t index) {
  if (supportStep != steps + 1) {
    supportStep = steps + 1;
    ++supportStamp;
    const float g = settings.gravity.norm();
    if (g > 0.0f) {
      const Vec3 up = -settings.gravity / g;
      const int n = dispatcher->getNumManifolds();
      auto held = [&](const btCollisionObject* o) {
        const int i = o->getUserIndex();
        return i < 0 ? o->isStaticOrKinematicObject()
                     : bodies[std::size_t(i)].supportMark == supportStamp;
      };
      // Passes until nothing changes: each pass climbs at least one level of a stack.
      for (bool changed = true; changed;) {
        changed = false;
        for (int m = 0; m < n; ++m) {
          const btPersistentManifold* mf = dispatcher->getManifoldByIndexInternal(m);
          const btCollisionObject* a = mf->getBody0();
          const btCollisionObject* b = mf->getBody1();
          for (int c = 0; c < mf->getNumContacts(); ++c) {
            const btManifoldPoint& cp = mf->getContactPoint(c);
            if (cp.getDistance() > settings.contactSlop) continue;
            const float along = up.dot(fromBt(cp.m_normalWorldOnB));  // from b toward a
            const btCollisionObject* top = along > 0.5f ? a : along < -0.5f ? b : nullptr;
            const btCollisionObject* under = top == a ? b : a;
            if (top == nullptr || top->getUserIndex() < 0 || !held(under)) continue;
            Body& t = bodies[std::size_t(top->getUserIndex())];
            if (t.supportMark == supportStamp) continue;
            t.supportMark = supportStamp;
            changed = true;
          }
        }
      }
    }
  }
  return bodies[index].supportMark == supportStamp;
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
    // Exact angular momentum about the origin: whatever pose the body ends in, its total
    // L = c x P + I omega changes by exactly what the particles exerted about the origin.
    const Vec3 c0 = fromBt(b.rigid->getCenterOfMassPosition());
    const Vec3 p0 = fromBt(b.rigid->getLinearVelocity()) / b.rigid->getInvMass();
    const Vec3 omega0 = fromBt(b.rigid->getAngularVelocity());
    const Vec3 spin0 = worldInertia(b) * omega0;
    // A free body takes the proxy's end pose: the particles moved it during the step, and the
    // next step's proxy must start where this one ended, or the contact reopens with an overlap
    // that the particle world resolves without momentum (moving the cluster by dx changes its
    // angular momentum about the origin by dx x p). A supported body keeps Bullet's pose: its
    // support holds it, and the impulse alone reaches Bullet's solver.
    // Resting contacts (a velocity change below 2 |g| dt, the particle world's resting speed)
    // keep Bullet's pose too: a box resting on a cluster would take the proxy's end pose with
    // the overlap the cluster's shape matching reopens, and sink step after step.
    const float resting = 2.0f * settings.gravity.norm() * settings.fixedDt;
    if (imp.linear.norm() * b.rigid->getInvMass() > resting && !supportedBody(i)) {
      const Pose end = particles.rigidProxyPose(b.proxy);
      if (end.position.allFinite() && end.orientation.coeffs().allFinite()) {
        b.rigid->setCenterOfMassTransform(
            btTransform(detail::bt(end.orientation), detail::bt(end.position)));
        b.rigid->updateInertiaTensor();
      }
    }
    const Vec3 c1 = fromBt(b.rigid->getCenterOfMassPosition());
    // Spin after = spin before + L_origin + c0 x P0 - c1 x (P0 + J). Without a pose change it is
    // L_origin - c x J, the impulses' moment about the centre where Bullet applies them; with
    // one it also absorbs the orbital term of the move, which cancels the lever-arm difference
    // to first order (the particles pushed the proxy at its moving centre).
    const Vec3 spin1 = spin0 + imp.angularAboutOrigin + c0.cross(p0) - c1.cross(p0 + imp.linear);
    if (b.proxyMassScale > 1.0f) {
      // Held up, with particles resting on it (shock propagation). The component along `up`
      // goes to Bullet whole: its support takes it. Sideways, the particles stood on a proxy
      // s times heavier than the body; handing the body the whole sideways impulse would make
      // it s / (cluster-to-body mass ratio) times more mobile than the proxy it stood for, and
      // a friction feedback between them diverges (measured: a 20 kg cluster on a 1 kg box
      // doubled its sideways jitter every two steps). The body gets the velocity change the
      // proxy had, J_t / s; the rest goes to its support, as static friction with the ground
      // would take it. The load of a resting cluster acts through its centre of mass (how it
      // spreads over the contacts of a nearly immovable proxy is undetermined, and whichever
      // edge took it would spin a light box).
      const float g = settings.gravity.norm();
      const Vec3 up = -settings.gravity / g;
      const Vec3 normal = up.dot(imp.linear) * up;
      const Vec3 j = normal + (imp.linear - normal) / b.proxyMassScale;
      b.rigid->applyCentralImpulse(detail::bt(j));
      b.rigid->applyTorqueImpulse(detail::bt(Vec3((b.loadCentre - c1).cross(j))));
    } else {
      b.rigid->applyCentralImpulse(detail::bt(imp.linear));
      b.rigid->applyTorqueImpulse(detail::bt(Vec3(spin1 - worldInertia(b) * omega0)));
    }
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

// Bullet bodies whose state turned non-finite during the step (DESIGN.md: detected,
// quarantined, reported): the body goes back to its last finite pose (the end of the previous
// step) with zero velocities and leaves the Bullet world, so it cannot poison the bodies it
// touches; it stays Rigid, answers queries, and returns to the world when the user sets its
// velocity (HybridWorld::setVelocity). Its proxy is parked.
void HybridWorld::Impl::quarantineRigid() {
  for (std::uint32_t i = 0; i < bodies.size(); ++i) {
    Body& b = bodies[i];
    if (!b.alive || b.rep != Representation::Rigid || b.quarantined) continue;
    const btTransform& t = b.rigid->getWorldTransform();
    const btQuaternion q = t.getRotation();
    const bool ok = std::isfinite(t.getOrigin().x() + t.getOrigin().y() + t.getOrigin().z() +
                                  q.x() + q.y() + q.z() + q.w()) &&
                    std::isfinite(b.rigid->getLinearVelocity().length2()) &&
                    std::isfinite(b.rigid->getAngularVelocity().length2());
    if (ok) {
      b.lastFinite = {fromBt(t.getOrigin()), detail::fromBt(q)};
      continue;
    }
    world->removeRigidBody(b.rigid.get());
    b.rigid->setCenterOfMassTransform(
        btTransform(detail::bt(b.lastFinite.orientation), detail::bt(b.lastFinite.position)));
    b.rigid->setLinearVelocity(btVector3(0, 0, 0));
    b.rigid->setAngularVelocity(btVector3(0, 0, 0));
    b.rigid->clearForces();
    b.quarantined = true;
    if (b.proxy.isSet() && !b.proxyParked) parkProxy(b);
    quarantined.push_back(idOf(i));
  }
}

void HybridWorld::Impl::stageReport() {
  quarantineRigid();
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
