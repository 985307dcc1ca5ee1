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

// ---- 2. rigid step --------------------------------------------------------------------------

void HybridWorld::Impl::stageRigidStep() {
  if (anyForce) applyRigidForces();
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
  if (particleReport != nullptr) {
    for (const pbd::GroupHandle& g : particleReport->quarantined)
      for (std::uint32_t k : particleBodies)
        if (bodies[k].particle.group == g) quarantined.push_back(idOf(k));
  }
  report.switches = switchEvents;
  report.fractures = fractureEvents;
  report.quarantined = quarantined;
  report.liveParticles = particles.particleCount();
  report.proxies = std::uint32_t(proxied.size());
}

}  // namespace chimera
