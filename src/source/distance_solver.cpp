// Distance solver: the coloured sweep of distance constraints, its SSE path and breakable links.
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <cmath>

#include "world_state.h"

namespace chimera::pbd {

#if defined(__SSE2__)
inline void ParticleWorld::Impl::projectFour(SweepParticle* ps, DistanceHot* hk) {
  __m128 d[4];
  for (int j = 0; j < 4; ++j)
    d[j] = _mm_sub_ps(_mm_load_ps(ps[hk[j].a].x.data()), _mm_load_ps(ps[hk[j].b].x.data()));
  __m128 dx = d[0], dy = d[1], dz = d[2], dw = d[3];
  _MM_TRANSPOSE4_PS(dx, dy, dz, dw);  // now lanes are constraints
  const __m128 len2 =
      _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
  const __m128 len = _mm_sqrt_ps(len2);
  const __m128 ok = _mm_cmpgt_ps(len, _mm_set1_ps(1e-12f));
  const __m128 rest = _mm_setr_ps(hk[0].rest, hk[1].rest, hk[2].rest, hk[3].rest);
  const __m128 c = _mm_sub_ps(len, rest);
  const __m128 invDenom =
      _mm_setr_ps(hk[0].invDenom, hk[1].invDenom, hk[2].invDenom, hk[3].invDenom);
  // Lanes with coincident particles get no correction (and divide by 1, not by 0).
  const __m128 safeLen = _mm_or_ps(_mm_and_ps(ok, len), _mm_andnot_ps(ok, _mm_set1_ps(1.0f)));
  const __m128 s = _mm_and_ps(ok, _mm_div_ps(_mm_sub_ps(_mm_setzero_ps(), c), safeLen));
  const __m128 lambda = _mm_and_ps(ok, _mm_mul_ps(_mm_sub_ps(_mm_setzero_ps(), c), invDenom));
  alignas(16) float lv[4];
  _mm_store_ps(lv, lambda);
  // Corrections in constraint-per-lane form, transposed back to one vector per constraint.
  const __m128 sa = _mm_mul_ps(s, _mm_setr_ps(hk[0].ka, hk[1].ka, hk[2].ka, hk[3].ka));
  const __m128 sb = _mm_mul_ps(s, _mm_setr_ps(hk[0].kb, hk[1].kb, hk[2].kb, hk[3].kb));
  __m128 ax = _mm_mul_ps(sa, dx), ay = _mm_mul_ps(sa, dy), az = _mm_mul_ps(sa, dz),
         aw = _mm_setzero_ps();
  __m128 bx = _mm_mul_ps(sb, dx), by = _mm_mul_ps(sb, dy), bz = _mm_mul_ps(sb, dz),
         bw = _mm_setzero_ps();
  _MM_TRANSPOSE4_PS(ax, ay, az, aw);
  _MM_TRANSPOSE4_PS(bx, by, bz, bw);
  const __m128 da[4] = {ax, ay, az, aw}, db[4] = {bx, by, bz, bw};
  for (int j = 0; j < 4; ++j) {
    hk[j].lambda = lv[j];
    float* xa = ps[hk[j].a].x.data();
    float* ca = ps[hk[j].a].corr.data();
    float* xb = ps[hk[j].b].x.data();
    float* cb = ps[hk[j].b].corr.data();
    _mm_store_ps(xa, _mm_add_ps(_mm_load_ps(xa), da[j]));
    _mm_store_ps(ca, _mm_add_ps(_mm_load_ps(ca), da[j]));
    _mm_store_ps(xb, _mm_sub_ps(_mm_load_ps(xb), db[j]));
    _mm_store_ps(cb, _mm_sub_ps(_mm_load_ps(cb), db[j]));
  }
}
#endif

namespace {

// The sweep's schedule (src/README.md, "Threads"): a group with at least kBigGroup links has
// each colour run cut into ranges of about kSweepChunk constraints; smaller groups are packed
// whole into ranges of about kSweepChunk. Fixed numbers: the ranges never depend on the
// thread count. Particles are copied in and out of the sweep's records kCopyGrain at a time.
constexpr std::uint32_t kSweepChunk = 512;
constexpr std::uint32_t kBigGroup = 8192;
constexpr std::uint32_t kCopyGrain = 4096;

}  // namespace

void ParticleWorld::Impl::rebuildDistanceHot(float h) {
  const float invH2 = 1.0f / (h * h);
  distanceHot.resize(distances.size());
  hotGeneral = false;
  for (std::size_t k = 0; k < distances.size(); ++k) {
    const DistanceC& d = distances[k];
    const float denom = w[d.a] + w[d.b] + d.compliance * invH2;
    const float inv = denom > 0.0f ? 1.0f / denom : 0.0f;
    const bool starts =
        k == 0 || d.colour != distances[k - 1].colour || owner[d.a] != owner[distances[k - 1].a];
    const bool fast = d.simple && !d.broken;
    hotGeneral = hotGeneral || !fast;
    distanceHot[k] = {d.a,          d.b, d.rest,   w[d.a] * inv,
                      w[d.b] * inv, inv, d.lambda, (fast ? 1u : 0u) | (starts ? 2u : 0u)};
  }
  hotH = h;
  hotDirty = false;

  // The schedule. A range may only begin where the one-thread sweep over everything would
  // stand: at a run start (four are never projected across one), or after a constraint or a
  // four it would take.
  sweepRanges.clear();
  sweepPhases.clear();
  const DistanceHot* hot = distanceHot.data();
  auto openPhase = [&] {
    if (sweepPhases.empty() || sweepPhases.back() != sweepRanges.size())
      sweepPhases.push_back(static_cast<std::uint32_t>(sweepRanges.size()));
  };
  bool packing = false;  // the last phase packs small groups
  for (const GroupRec& g : groups) {
    const std::uint32_t gb = g.distances.first, ge = g.distances.end();
    if (gb == ge) continue;
    if (g.distances.count < kBigGroup) {
      if (!packing) openPhase();
      packing = true;
      if (!sweepRanges.empty() && sweepPhases.back() < sweepRanges.size() &&
          sweepRanges.back().end == gb && gb - sweepRanges.back().begin < kSweepChunk)
        sweepRanges.back().end = ge;
      else
        sweepRanges.push_back({gb, ge});
      continue;
    }
    packing = false;
    std::uint32_t k = gb;
    while (k < ge) {
      openPhase();  // one phase per colour run
      std::uint32_t chunk = k;
      std::uint32_t runEnd = k + 1;
      while (runEnd < ge && !(hot[runEnd].fast & 2u)) ++runEnd;
      while (k < runEnd) {
        if (k - chunk >= kSweepChunk) {
          sweepRanges.push_back({chunk, k});
          chunk = k;
        }
        const bool four = (hot[k].fast & 1u) && k + 3 < runEnd &&
                          (hot[k + 1].fast & hot[k + 2].fast & hot[k + 3].fast & 1u);
        k += four ? 4u : 1u;
      }
      sweepRanges.push_back({chunk, runEnd});
    }
  }
  openPhase();  // the end of the last phase
}

// The sweep over distanceHot[begin, end): what the one-thread sweep does there.
void ParticleWorld::Impl::sweepRange(std::uint32_t begin, std::uint32_t end) {
  SweepParticle* __restrict ps = sweep.data();
  DistanceHot* __restrict hot = distanceHot.data();
  for (std::uint32_t k = begin; k < end; ++k) {
    DistanceHot& hk = hot[k];
    if (!(hk.fast & 1u)) continue;
#if defined(__SSE2__)
    // Four constraints of one colour run share no particle: project them together, with one
    // square root and one division for all four (those bound the scalar loop's speed). Each
    // lane computes exactly what the scalar code below would.
    if (k + 3 < end && (hot[k + 1].fast & hot[k + 2].fast & hot[k + 3].fast & 1u) &&
        !((hot[k + 1].fast | hot[k + 2].fast | hot[k + 3].fast) & 2u)) {
      projectFour(ps, hot + k);
      k += 3;
      continue;
    }
#endif
    // The common case inline: with one iteration per sub-step lambda starts at 0, so
    // dlambda = -C / (w_a + w_b + alpha~); the corrections are w dlambda n.
    SweepParticle& pa = ps[hk.a];
    SweepParticle& pb = ps[hk.b];
    const Eigen::Vector4f d = pa.x - pb.x;
    const float len = std::sqrt(d.dot(d));
    if (!(len > 1e-12f)) {
      hk.lambda = 0.0f;
      continue;
    }
    const float c = len - hk.rest;
    hk.lambda = -c * hk.invDenom;
    const float s = -c / len;
    const Eigen::Vector4f da = (hk.ka * s) * d, db = (hk.kb * s) * d;
    pa.x += da;
    pa.corr += da;
    pb.x -= db;
    pb.corr -= db;
  }
}

void ParticleWorld::Impl::solveDistances(float h) {
  if (hotDirty || h != hotH) rebuildDistanceHot(h);
  // No distance constraints (grains, rigid clusters): the copies below would move nothing, and
  // the sweep's 32 bytes per particle are never allocated.
  if (distanceHot.empty()) return;
  const float invH2 = 1.0f / (h * h);
  // The sweep works on a padded copy holding each particle's position and correction in one
  // 32-byte record: one cache line per particle touched instead of two, and aligned 4-wide
  // arithmetic. The copies in and out are two linear passes; the sweep itself visits each
  // particle about 2 * links / particles times in scattered order, which is what costs.
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  sweep.resize(n);
  // Distances are the first corrections of a sub-step: corr is still zero here.
  parallelFor(0, n, kCopyGrain, [this](std::uint32_t b, std::uint32_t e) {
    const float* __restrict src = x.data()->data();
    SweepParticle* __restrict dst = sweep.data();
    for (std::uint32_t i = b; i < e; ++i) {
      const std::size_t k = 3 * std::size_t(i);
      dst[i].x = Eigen::Vector4f(src[k], src[k + 1], src[k + 2], 0.0f);
      dst[i].corr.setZero();
    }
  });
  // Phase by phase; the ranges of a phase touch disjoint particles.
  for (std::size_t p = 0; p + 1 < sweepPhases.size(); ++p) {
    const std::uint32_t r0 = sweepPhases[p], r1 = sweepPhases[p + 1];
    if (r1 - r0 == 1) {
      sweepRange(sweepRanges[r0].begin, sweepRanges[r0].end);
      continue;
    }
    parallelFor(r0, r1, 1, [this](std::uint32_t b, std::uint32_t e) {
      for (std::uint32_t r = b; r < e; ++r) sweepRange(sweepRanges[r].begin, sweepRanges[r].end);
    });
  }
  parallelFor(0, n, kCopyGrain, [this](std::uint32_t b, std::uint32_t e) {
    float* __restrict xo = x.data()->data();
    float* __restrict co = corr.data()->data();
    const SweepParticle* __restrict src = sweep.data();
    for (std::uint32_t i = b; i < e; ++i) {
      for (int c = 0; c < 3; ++c) {
        xo[3 * i + c] = src[i].x[c];
        co[3 * i + c] = src[i].corr[c];
      }
    }
  });
  DistanceHot* __restrict hot = distanceHot.data();
  const std::size_t count = distanceHot.size();
  if (!hotGeneral) return;
  // The rest (inequalities, breakable links) by the general projection, after the fast sweep.
  for (std::size_t k = 0; k < count; ++k) {
    DistanceC& d = distances[k];
    if ((hot[k].fast & 1u) || d.broken) continue;
    const std::uint32_t a = d.a, b = d.b;
    d.lambda = 0.0f;
    Vec3 da, db;
    const float c = solveDistance(x[a], w[a], x[b], w[b], d.rest, d.kind, d.compliance * invH2,
                                  d.lambda, da, db);
    hot[k].lambda = d.lambda;
    move(a, da);
    move(b, db);
    const float force = std::fabs(d.lambda) * invH2;
    const float strain = d.rest > 0.0f ? std::fabs(c) / d.rest : 0.0f;
    if (force > d.breakForce || strain > d.breakStrain) {
      d.broken = true;
      hot[k].fast &= ~1u;
      const std::uint32_t dense = owner[a];
      const GroupRec& g = groups[dense];
      broken.push_back({handleOf(dense), d.defIndex, a - g.particles.first, b - g.particles.first,
                        force, strain});
    }
  }
}

}  // namespace chimera::pbd
