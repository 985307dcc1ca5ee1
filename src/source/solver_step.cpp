// The step: candidate search, pre-stabilisation, sub-steps (predict ... velocity pass), quarantine.
#include <algorithm>
#include <cmath>
#include <limits>

#include "world_state.h"

namespace chimera::pbd {

// The stages in order; src/README.md "The step" describes each.
const StepReport& ParticleWorld::step(float dt) {
  // Below a microsecond, h^-2 in the XPBD terms overflows single precision's useful range.
  if (!(std::isfinite(dt) && dt >= 1e-6f))
    fail("step(dt): dt must be finite and >= 1e-6 s, got ", dt);
  Impl& m = *impl_;
  m.compact();  // groups removed since the last step leave the arrays
  m.report.quarantined.clear();
  const std::uint64_t guardedBefore = m.guardedIslands;
  m.broken.clear();
  for (ProxyRec& pr : m.proxies) {
    pr.impulse = ProxyImpulse{};
    m.updateProxyInertia(pr);
  }
  std::copy(m.x.begin(), m.x.end(), m.xStart.begin());
  const float h = dt / static_cast<float>(m.settings.substeps);
  m.lastH = h;
  m.findCandidates(dt);
  m.preStabilize();
  const bool summaries = m.settings.contactSummaries;
  if (summaries) m.beginSummaries();
  for (int s = 0; s < m.settings.substeps; ++s) {
    m.substep(h);
    if (summaries) m.summarizeSubstep();
  }
  for (std::size_t k = 0; k < m.distanceHot.size(); ++k)
    m.distances[k].lambda = m.distanceHot[k].lambda;
  m.quarantineNonFinite();
  if (summaries) {
    m.summarizeSensors();
    m.finishSummaries();
  } else {
    m.report.contacts = {};
  }
  ++m.positionsVersion;
  m.report.brokenLinks = std::span<const BrokenLink>(m.broken.data(), m.broken.size());
  m.report.particleContacts = static_cast<std::uint32_t>(m.pairs.size());
  std::uint32_t colliderContacts = 0;
  for (const ActiveContact& c : m.active) colliderContacts += c.b == kNone ? 1u : 0u;
  m.report.colliderContacts = colliderContacts;
  m.report.energyGuardedIslands = static_cast<std::uint32_t>(m.guardedIslands - guardedBefore);
  return m.report;
}

void ParticleWorld::Impl::substep(float h) {
  predict(h);
  solveDistances(h);
  solveVolumes(h);
  solveAttachments(h);
  solveProxyAttachments(h);
  solveBodyJoints(h);
  solveGenerals(h);
  solveShapes();
  solveContacts(h);
  updateVelocities(h);
  velocityPass(h);
}

// Free particles: x += h v + h^2 g / 2. Particles of rigid clusters move as their body would:
// c += h V + h^2 g / 2 and a rotation by omega h about c, so free flight needs no correction.
void ParticleWorld::Impl::predict(float h) {
  advanceProxies(h);
  const Vec3 dg = (0.5f * h * h) * settings.gravity;
  const float travel = settings.maxSubstepTravel;
  if (travel > 0.0f) {
    // Speed clamp of free particles (rigid clusters below): |v| h <= travel r.
    const float perH = travel / h;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!(w[i] > 0.0f) || rigidOf[i] != kNone) continue;
      const float lim = perH * radius[i], s2 = v[i].squaredNorm();
      if (s2 > lim * lim) v[i] *= lim / std::sqrt(s2);
    }
  }
  // Rigid clusters, free particles and the copies below each write only their own entries:
  // parallel in chunks of a fixed size (src/README.md, "Threads").
  constexpr std::uint32_t kBodyGrain = 32, kParticleGrain = 4096;
  const std::uint32_t bodyCount = static_cast<std::uint32_t>(shapes.size());
  parallelFor(0, bodyCount, kBodyGrain, [this](std::uint32_t b, std::uint32_t e) {
    for (std::uint32_t k = b; k < e; ++k)
      if (isLiveBody(k)) measureBody(k);  // at the positions before the move
  });
  // vSub and xHome serve contacts only: a step without contact candidates skips them.
  const bool contacts = !pairs.empty() || !statics.empty() || !proxyCands.empty();
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  parallelFor(0, n, kParticleGrain, [&](std::uint32_t b, std::uint32_t e) {
    if (contacts) {
      std::copy(v.begin() + b, v.begin() + e, vSub.begin() + b);
      std::copy(x.begin() + b, x.begin() + e, xHome.begin() + b);
      std::fill(contactCorr.begin() + b, contactCorr.begin() + e, Vec3::Zero());
    }
    std::copy(x.begin() + b, x.begin() + e, xPrev.begin() + b);
    Vec3* __restrict px = x.data();
    const Vec3* __restrict pv = v.data();
    const float* __restrict pw = w.data();
    for (std::uint32_t i = b; i < e; ++i)
      if (pw[i] > 0.0f) px[i] += h * pv[i] + dg;
    std::fill(corr.begin() + b, corr.begin() + e, Vec3::Zero());
  });
  parallelFor(0, bodyCount, kBodyGrain, [&](std::uint32_t kb, std::uint32_t ke) {
    for (std::uint32_t k = kb; k < ke; ++k) predictBody(k, h, dg);
  });
}

// A rigid cluster's predict: its particles move as the body would.
void ParticleWorld::Impl::predictBody(std::uint32_t k, float h, const Vec3& dg) {
  const float travel = settings.maxSubstepTravel;
  {
    if (!isLiveBody(k)) return;
    RigidBodyState& b = bodies[k];
    b.v = b.momentum * b.invMass;
    if (travel > 0.0f) {
      float rMin = std::numeric_limits<float>::infinity();
      const ShapeC& sc = shapes[k];
      for (std::uint32_t j = sc.members.first; j < sc.members.end(); ++j)
        if (rigidOf[shapeIdx[j]] == k) rMin = std::min(rMin, radius[shapeIdx[j]]);
      const float lim = travel * rMin / h, s2 = b.v.squaredNorm();
      if (s2 > lim * lim) {
        const float f = lim / std::sqrt(s2);
        b.v *= f;
        b.momentum *= f;
      }
    }
    b.omega = b.invInertia * b.angularMomentum;
    b.vStart = b.v;
    b.omegaStart = b.omega;
    const Mat3 rot = detail::freeRotation(b.axes, b.principal, b.angularMomentum, h);
    const Vec3 move = h * b.v + dg;
    const ShapeC& s = shapes[k];
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] != k) continue;
      x[i] = b.c + move + rot * (xPrev[i] - b.c);
    }
  }
}

void ParticleWorld::Impl::updateVelocities(float h) {
  // v = (x - x*) / h + h g / 2 with x - x* = h v + h^2 g / 2 + corrections, written so that
  // the rounding of x does not enter.
  const float invH = 1.0f / h;
  const Vec3 dv = h * settings.gravity;
  const float keep = std::max(0.0f, 1.0f - settings.linearDamping * h);
  parallelFor(0, static_cast<std::uint32_t>(x.size()), 4096, [&](std::uint32_t b, std::uint32_t e) {
    for (std::uint32_t i = b; i < e; ++i) {
      if (w[i] > 0.0f)
        v[i] = (v[i] + dv + corr[i] * invH) * keep;
      else
        v[i] = Vec3::Zero();
    }
  });
}

void ParticleWorld::Impl::quarantineNonFinite() {
  for (std::uint32_t gi = 0; gi < groups.size(); ++gi) {
    GroupRec& g = groups[gi];
    bool ok = true;
    for (std::uint32_t i = g.particles.first; i < g.particles.end() && ok; ++i)
      ok = x[i].allFinite() && v[i].allFinite();
    if (ok) continue;
    for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i) {
      x[i] = xStart[i];
      xPrev[i] = xStart[i];
      v[i] = Vec3::Zero();
      w[i] = 0.0f;
      hotDirty = true;
    }
    g.quarantined = true;
    untrack(g);
    report.quarantined.push_back(handleOf(gi));
  }
  // A quarantined group is frozen: make sure its lambdas are finite too.
  for (DistanceC& d : distances)
    if (!std::isfinite(d.lambda)) d.lambda = 0.0f;
}

}  // namespace chimera::pbd
