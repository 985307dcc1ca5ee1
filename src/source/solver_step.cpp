// The step: candidate search, pre-stabilisation, sub-steps (predict ... velocity pass), quarantine.
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "world_state.h"

namespace chimera::pbd {

namespace {

#if defined(__SSE2__)
// Four consecutive particles' Vec3s are twelve floats, three SSE vectors: (0x 0y 0z 1x),
// (1y 1z 2x 2y), (2z 3x 3y 3z). `pattern` is a per-coordinate constant laid out the same way,
// `masks` each float's "w > 0" of its particle: a per-particle loop as three vertical ones.
struct FourParticles {
  explicit FourParticles(const Vec3& c)
      : pattern{_mm_setr_ps(c.x(), c.y(), c.z(), c.x()), _mm_setr_ps(c.y(), c.z(), c.x(), c.y()),
                _mm_setr_ps(c.z(), c.x(), c.y(), c.z())} {}
  static void masks(const float* w, __m128 m[3]) {
    const __m128 pos = _mm_cmpgt_ps(_mm_loadu_ps(w), _mm_setzero_ps());
    m[0] = _mm_shuffle_ps(pos, pos, _MM_SHUFFLE(1, 0, 0, 0));
    m[1] = _mm_shuffle_ps(pos, pos, _MM_SHUFFLE(2, 2, 1, 1));
    m[2] = _mm_shuffle_ps(pos, pos, _MM_SHUFFLE(3, 3, 3, 2));
  }
  __m128 pattern[3];
};
#endif

}  // namespace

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
    m.substep(h, s + 1 == m.settings.substeps);
    if (summaries) m.summarizeSubstep();
  }
  m.lambdasInHot = m.hotLambda.size() == m.distances.size();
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

void ParticleWorld::Impl::substep(float h, bool last) {
  lastSubstep = last;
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
    std::uint32_t i = b;
#if defined(__SSE2__)
    // Four particles at a time, each coordinate as below: x + (h v + dg) where w > 0.
    {
      float* __restrict fx = px->data();
      const float* __restrict fv = pv->data();
      const FourParticles four(dg);
      const __m128 sh = _mm_set1_ps(h);
      for (; i + 4 <= e; i += 4) {
        __m128 m[3];
        four.masks(pw + i, m);
        for (int q = 0; q < 3; ++q) {
          const std::size_t f = 3 * std::size_t(i) + 4 * std::size_t(q);
          const __m128 x0 = _mm_loadu_ps(fx + f);
          const __m128 x1 =
              _mm_add_ps(x0, _mm_add_ps(_mm_mul_ps(sh, _mm_loadu_ps(fv + f)), four.pattern[q]));
          _mm_storeu_ps(fx + f, _mm_or_ps(_mm_and_ps(m[q], x1), _mm_andnot_ps(m[q], x0)));
        }
      }
    }
#endif
    for (; i < e; ++i)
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
    std::uint32_t i = b;
#if defined(__SSE2__)
    // Four particles (twelve floats, three vectors) at a time, each coordinate by the scalar
    // expression below in its order, ((v + dv) + corr / h) keep, masked to 0 where w = 0.
    const float* __restrict pc = corr.data()->data();
    float* __restrict pv = v.data()->data();
    const FourParticles four(dv);
    const __m128 sInvH = _mm_set1_ps(invH), sKeep = _mm_set1_ps(keep);
    for (; i + 4 <= e; i += 4) {
      __m128 m[3];
      four.masks(w.data() + i, m);
      for (int q = 0; q < 3; ++q) {
        const std::size_t f = 3 * std::size_t(i) + 4 * std::size_t(q);
        const __m128 vn = _mm_mul_ps(_mm_add_ps(_mm_add_ps(_mm_loadu_ps(pv + f), four.pattern[q]),
                                                _mm_mul_ps(_mm_loadu_ps(pc + f), sInvH)),
                                     sKeep);
        _mm_storeu_ps(pv + f, _mm_and_ps(m[q], vn));
      }
    }
#endif
    for (; i < e; ++i) {
      if (w[i] > 0.0f)
        v[i] = (v[i] + dv + corr[i] * invH) * keep;
      else
        v[i] = Vec3::Zero();
    }
  });
}

namespace {

// Whether every coordinate of `a` in range `r` is finite: no exponent field all ones. A
// branch-free pass over the floats' bits (the compiler vectorises it), where a loop of
// allFinite() calls stopping at the first failure costs a branch per coordinate.
bool allFinite(const std::vector<Vec3>& a, Range r) {
  const float* f = a.data()->data() + 3 * std::size_t(r.first);
  const std::size_t n = 3 * std::size_t(r.count);
  std::uint32_t bad = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto bits = std::bit_cast<std::uint32_t>(f[i]);
    bad |= (bits & 0x7f800000u) == 0x7f800000u ? 1u : 0u;
  }
  return bad == 0;
}

}  // namespace

void ParticleWorld::Impl::quarantineNonFinite() {
  for (std::uint32_t gi = 0; gi < groups.size(); ++gi) {
    GroupRec& g = groups[gi];
    if (allFinite(x, g.particles) && allFinite(v, g.particles)) continue;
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
  // A quarantined group is frozen; its lambdas read as 0 where they are not finite
  // (syncLambdas, lambdaOf).
}

}  // namespace chimera::pbd
