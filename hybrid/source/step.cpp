// HybridWorld::step: the stage driver (the seven stages of hybrid/README.md, each timed).
#include "world_impl.h"

#include <chrono>

namespace chimera {

// Structural changes (switches, fractures) happen in stage 1 only; the later stages read and
// queue. Where each stage lives:
//   1. commands       stageCommands      switching.cpp
//   2. rigid step     stageRigidStep     here (forces: actions.cpp)
//   3. gather         stageGather        coupling.cpp
//   4. particle step  stageParticleStep  here (forces: actions.cpp)
//   5. write back     stageWriteBack     coupling.cpp
//   6. policies       stagePolicies      policies.cpp
//   7. report         stageReport        here (quarantine: quarantine.cpp)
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
  // The energy ledger samples the world where a stage can change its state; stages that did
  // nothing this step (no switch, no particle) reuse the previous sample.
  // Its samples are timed apart (StepProfile::ledger): each is O(bodies and particles), a
  // diagnostic's cost, not the stage's; the stage laps skip them.
  const bool ledger = w.settings.energyLedger;
  EnergyLedger& e = w.report.energy;
  double at = 0.0;
  p.ledger = 0.0;
  auto timed = [&](auto&& sample) {
    const Clock::time_point t0 = Clock::now();
    sample();
    const Clock::time_point t1 = Clock::now();
    p.ledger += std::chrono::duration<double, std::milli>(t1 - t0).count();
    t += t1 - t0;  // the running stage's lap excludes the sample
  };
  auto account = [&](double& into, const char* stage) {
    timed([&] {
      const double now = w.ledgerSample(stage);
      into = now - at;
      at = now;
    });
  };
  if (ledger) {
    e = EnergyLedger{};
    timed([&] { e.start = at = w.ledgerSample(nullptr); });
    e.external = w.ledgerValid ? e.start - w.ledgerEnd : 0.0;
  }
  w.stageCommands();
  if (ledger &&
      (!w.switchEvents.empty() || !w.fractureEvents.empty() || w.report.debris.removedPieces > 0))
    timed([&] {
      // Only the bodies stage 1 touched changed (energy_ledger.cpp): O(those), not O(world).
      const double now = w.ledgerCommands(at);
      e.commands = now - at;
      at = now;
    });
  lap(p.commands);
  w.stageRigidStep();
  if (ledger) account(e.rigidStep, "rigidStep");
  lap(p.rigidStep);
  w.stageGather();
  lap(p.gather);
  w.stageParticleStep();
  if (ledger && w.particleReport != nullptr) account(e.particleStep, "particleStep");
  lap(p.particleStep);
  w.stageWriteBack();
  if (ledger && w.particleReport != nullptr && !w.proxied.empty())
    account(e.writeBack, "writeBack");
  lap(p.writeBack);
  w.stagePolicies();
  lap(p.policies);
  w.stageReport();
  if (ledger) {
    e.end = w.ledgerEnd = at;
    w.ledgerValid = true;
  }
  lap(p.report);
  p.total = std::chrono::duration<double, std::milli>(t - start).count();
  ++w.steps;
  return w.report;
}

// ---- 2. rigid step --------------------------------------------------------------------------

void HybridWorld::Impl::stageRigidStep() {
  if (anyForce) applyRigidForces();
  // Loads of particles resting on supported bodies, from the last write-back (coupling.cpp).
  for (std::uint32_t i : loaded) {
    detail::Body& b = bodies[i];
    if (b.alive && b.rep == Representation::Rigid && !b.rigid.quarantined) {
      b.rigid.body->applyCentralImpulse(detail::bt(b.proxy.deferredImpulse));
      b.rigid.body->applyTorqueImpulse(detail::bt(b.proxy.deferredTorque));
      b.rigid.body->activate(true);
    }
    b.proxy.deferredImpulse = Vec3::Zero();
    b.proxy.deferredTorque = Vec3::Zero();
  }
  loaded.clear();
  // Kinematic targets: the body is placed at its target before Bullet's step, whose
  // saveKinematicState gives it the velocity from its last pose (the interpolation transform)
  // to the target over dt: contacts see that velocity, and the body ends the step at the target.
  for (std::uint32_t k : pendingTargets) {
    detail::Body& b = bodies[k];
    if (!b.alive || !b.targetPending) continue;
    b.targetPending = false;
    b.rigid.body->setWorldTransform(btTransform(detail::bt(b.kinematicTarget.orientation),
                                                detail::bt(b.kinematicTarget.position)));
  }
  pendingTargets.clear();
  // One Bullet step of exactly dt (no interpolation, no accumulator).
  world->stepSimulation(settings.fixedDt, 0);
}

// ---- 4. particle step -----------------------------------------------------------------------

void HybridWorld::Impl::stageParticleStep() {
  particleReport = nullptr;
  if (particles.particleCount() == 0) return;
  if (anyForce) applyParticleForces();
  anyForce = false;
  particleReport = &particles.step(settings.fixedDt);
}

// ---- 7. report ------------------------------------------------------------------------------

void HybridWorld::Impl::stageReport() {
  quarantineRigid();
  quarantinedRopes.clear();
  if (particleReport != nullptr) {
    for (const pbd::GroupHandle& g : particleReport->quarantined) {
      for (std::uint32_t k : particleBodies)
        if (bodies[k].particle.group == g) quarantined.push_back(idOf(k));
      for (std::uint32_t r = 0; r < ropes.size(); ++r)
        if (ropes[r].group == g) quarantinedRopes.push_back(ropeSlots.idOf(r));
    }
  }
  report.switches = switchEvents;
  report.fractures = fractureEvents;
  report.quarantined = quarantined;
  report.quarantinedRopes = quarantinedRopes;
  gatherContacts();
  report.liveParticles = particles.particleCount();
  report.proxies = std::uint32_t(proxied.size());
}

}  // namespace chimera
