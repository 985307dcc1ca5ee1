// Distance solver: the coloured sweep of distance constraints, its SSE path and breakable links.
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define CHIMERA_SWEEP_AVX 1
#endif
#include <cmath>

#include "world_state.h"

namespace chimera::pbd {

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
  syncLambdas();  // hotLambda is refilled from `distances` below
  const float invH2 = 1.0f / (h * h);
  const std::size_t count = distances.size();
  hotOffA.resize(count);
  hotOffB.resize(count);
  hotRest.resize(count);
  hotKa.resize(count);
  hotKb.resize(count);
  hotInvDenom.resize(count);
  hotLambda.resize(count);
  hotGeneral = false;
  for (std::size_t k = 0; k < count; ++k) {
    const DistanceC& d = distances[k];
    const float denom = w[d.a] + w[d.b] + d.compliance * invH2;
    const float inv = denom > 0.0f ? 1.0f / denom : 0.0f;
    hotGeneral = hotGeneral || !(d.simple && !d.broken);
    hotOffA[k] = d.a * std::uint32_t{sizeof(SweepParticle)};
    hotOffB[k] = d.b * std::uint32_t{sizeof(SweepParticle)};
    hotRest[k] = d.rest;
    hotKa[k] = w[d.a] * inv;
    hotKb[k] = w[d.b] * inv;
    hotInvDenom[k] = inv;
    hotLambda[k] = d.lambda;
  }
  hotH = h;
  hotDirty = false;

  // The jobs, as constraint spans first. A job may only begin where the one-thread sweep over
  // everything would stand: at a run start (four are never projected across one), or after a
  // constraint or a four it would take.
  const auto fast = [this](std::uint32_t k) { return distances[k].simple && !distances[k].broken; };
  const auto startsRun = [this](std::uint32_t k) {
    return k == 0 || distances[k].colour != distances[k - 1].colour ||
           owner[distances[k].a] != owner[distances[k - 1].a];
  };
  sweepRanges.clear();
  sweepPhases.clear();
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
      while (runEnd < ge && !startsRun(runEnd)) ++runEnd;
      while (k < runEnd) {
        if (k - chunk >= kSweepChunk) {
          sweepRanges.push_back({chunk, k});
          chunk = k;
        }
        const bool four = fast(k) && k + 3 < runEnd && fast(k + 1) && fast(k + 2) && fast(k + 3);
        k += four ? 4u : 1u;
      }
      sweepRanges.push_back({chunk, runEnd});
    }
  }
  openPhase();  // the end of the last phase

  // Each job's constraint span as segments: the maximal spans of fast constraints within it
  // that cross no run start. Projecting a segment four at a time from its start is what the
  // one-thread sweep did constraint by constraint (it took a four wherever the next four were
  // fast, in one run and in the job), so the bits are the same. Jobs become segment spans.
  sweepSegments.clear();
  for (SweepRange& job : sweepRanges) {
    const auto first = static_cast<std::uint32_t>(sweepSegments.size());
    std::uint32_t k = job.begin;
    while (k < job.end) {
      if (!fast(k)) {
        ++k;
        continue;
      }
      const std::uint32_t b = k++;
      while (k < job.end && fast(k) && !startsRun(k)) ++k;
      sweepSegments.push_back({b, k});
    }
    job = {first, static_cast<std::uint32_t>(sweepSegments.size())};
  }
}

// The sweep over the segments [firstSegment, endSegment): what the one-thread sweep does there.
// kLambda: store each constraint's lambda (the last sub-step of a step).
template <bool kLambda>
void ParticleWorld::Impl::sweepRange(std::uint32_t firstSegment, std::uint32_t endSegment) {
  char* __restrict ps = reinterpret_cast<char*>(sweep.data());
  const std::uint32_t* __restrict ia = hotOffA.data();
  const std::uint32_t* __restrict ib = hotOffB.data();
  const float* __restrict rest = hotRest.data();
  const float* __restrict ka = hotKa.data();
  const float* __restrict kb = hotKb.data();
  const float* __restrict invDenom = hotInvDenom.data();
  float* __restrict lambda = hotLambda.data();
  for (std::uint32_t sg = firstSegment; sg < endSegment; ++sg) {
    const std::uint32_t end = sweepSegments[sg].end;
    std::uint32_t k = sweepSegments[sg].begin;
#if defined(__SSE2__)
    // Four constraints of one colour run share no particle: project them together, with one
    // square root and one division for all four (those bound the scalar loop's speed). Each
    // lane does the scalar code's operations, except that it sums the squared length as
    // (dx dx + dy dy) + dz dz where Eigen's dot below sums (dx dx + dz dz) + dy dy: which
    // constraints go four at a time depends only on the sweep order, so the bits do not.
    for (; k + 4 <= end; k += 4) {
      float* xa[4];
      float* xb[4];
      __m128 d[4];
      for (int j = 0; j < 4; ++j) {
        xa[j] = reinterpret_cast<float*>(ps + ia[k + j]);  // SweepParticle::x
        xb[j] = reinterpret_cast<float*>(ps + ib[k + j]);
        d[j] = _mm_sub_ps(_mm_load_ps(xa[j]), _mm_load_ps(xb[j]));
      }
      __m128 dx = d[0], dy = d[1], dz = d[2], dw = d[3];
      _MM_TRANSPOSE4_PS(dx, dy, dz, dw);  // now lanes are constraints
      const __m128 len2 =
          _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      const __m128 len = _mm_sqrt_ps(len2);
      const __m128 ok = _mm_cmpgt_ps(len, _mm_set1_ps(1e-12f));
      const __m128 c = _mm_sub_ps(len, _mm_loadu_ps(rest + k));
      const __m128 negC = _mm_sub_ps(_mm_setzero_ps(), c);
      // Lanes with coincident particles get no correction (and divide by 1, not by 0).
      const __m128 safeLen = _mm_or_ps(_mm_and_ps(ok, len), _mm_andnot_ps(ok, _mm_set1_ps(1.0f)));
      const __m128 s = _mm_and_ps(ok, _mm_div_ps(negC, safeLen));
      if constexpr (kLambda)
        _mm_storeu_ps(lambda + k, _mm_and_ps(ok, _mm_mul_ps(negC, _mm_loadu_ps(invDenom + k))));
      const __m128 sa = _mm_mul_ps(s, _mm_loadu_ps(ka + k));
      const __m128 sb = _mm_mul_ps(s, _mm_loadu_ps(kb + k));
      // Each constraint's correction (sa d, with d's fourth lane 0) from its own difference
      // vector and its factor broadcast: the products the scalar code forms, without
      // transposing back.
      const __m128 sa4[4] = {_mm_shuffle_ps(sa, sa, 0x00), _mm_shuffle_ps(sa, sa, 0x55),
                             _mm_shuffle_ps(sa, sa, 0xaa), _mm_shuffle_ps(sa, sa, 0xff)};
      const __m128 sb4[4] = {_mm_shuffle_ps(sb, sb, 0x00), _mm_shuffle_ps(sb, sb, 0x55),
                             _mm_shuffle_ps(sb, sb, 0xaa), _mm_shuffle_ps(sb, sb, 0xff)};
      for (int j = 0; j < 4; ++j) {
        const __m128 da = _mm_mul_ps(sa4[j], d[j]);
        const __m128 db = _mm_mul_ps(sb4[j], d[j]);
        float* ca = xa[j] + 4;  // SweepParticle::corr follows x
        float* cb = xb[j] + 4;
        _mm_store_ps(xa[j], _mm_add_ps(_mm_load_ps(xa[j]), da));
        _mm_store_ps(ca, _mm_add_ps(_mm_load_ps(ca), da));
        _mm_store_ps(xb[j], _mm_sub_ps(_mm_load_ps(xb[j]), db));
        _mm_store_ps(cb, _mm_sub_ps(_mm_load_ps(cb), db));
      }
    }
#endif
    // The common case inline: with one iteration per sub-step lambda starts at 0, so
    // dlambda = -C / (w_a + w_b + alpha~); the corrections are w dlambda n.
    for (; k < end; ++k) {
      SweepParticle& pa = *reinterpret_cast<SweepParticle*>(ps + ia[k]);
      SweepParticle& pb = *reinterpret_cast<SweepParticle*>(ps + ib[k]);
      const Eigen::Vector4f d = pa.x - pb.x;
      const float len = std::sqrt(d.dot(d));
      if (!(len > 1e-12f)) {
        if constexpr (kLambda) lambda[k] = 0.0f;
        continue;
      }
      const float c = len - rest[k];
      if constexpr (kLambda) lambda[k] = -c * invDenom[k];
      const float sc = -c / len;
      const Eigen::Vector4f da = (ka[k] * sc) * d, db = (kb[k] * sc) * d;
      pa.x += da;
      pa.corr += da;
      pb.x -= db;
      pb.corr -= db;
    }
  }
}

#if defined(CHIMERA_SWEEP_AVX)
// sweepRange in AVX: per four constraints the same loads, differences, transpose, square
// root, division and products as the SSE loop above, lane for lane; what differs is the
// encoding (three operands: no register copies) and the update of each particle, whose x and
// corr (one 32-byte SweepParticle) take the same correction in one 256-bit add: the two halves
// of (d, d) * (s k) are the SSE loop's two products. Tail and scalar lanes as above.
template <bool kLambda>
__attribute__((target("avx"))) void ParticleWorld::Impl::sweepRangeAvx(std::uint32_t firstSegment,
                                                                       std::uint32_t endSegment) {
  char* __restrict ps = reinterpret_cast<char*>(sweep.data());
  const std::uint32_t* __restrict ia = hotOffA.data();
  const std::uint32_t* __restrict ib = hotOffB.data();
  const float* __restrict rest = hotRest.data();
  const float* __restrict ka = hotKa.data();
  const float* __restrict kb = hotKb.data();
  const float* __restrict invDenom = hotInvDenom.data();
  float* __restrict lambda = hotLambda.data();
  for (std::uint32_t sg = firstSegment; sg < endSegment; ++sg) {
    const std::uint32_t end = sweepSegments[sg].end;
    std::uint32_t k = sweepSegments[sg].begin;
    // Eight at a time while eight remain, then a four: the lanes compute what they computed
    // four at a time (the same operations lane by lane), and the constraints left to the
    // scalar tail are the same. Eight lanes halve the square roots and divisions in flight
    // per constraint, which is what the four-wide loop waited on.
    for (; k + 8 <= end; k += 8) {
      float* pa[8];
      float* pb[8];
      __m256 dd[8];
      for (int j = 0; j < 8; ++j) {
        pa[j] = reinterpret_cast<float*>(ps + ia[k + j]);
        pb[j] = reinterpret_cast<float*>(ps + ib[k + j]);
        dd[j] = _mm256_sub_ps(_mm256_broadcast_ps(reinterpret_cast<const __m128*>(pa[j])),
                              _mm256_broadcast_ps(reinterpret_cast<const __m128*>(pb[j])));
      }
      // Rows (d_j, d_{j+4}) in the two halves; one in-lane transpose gives dx, dy, dz with
      // constraint j in lane j.
      __m256 r0 = _mm256_blend_ps(dd[0], dd[4], 0xf0), r1 = _mm256_blend_ps(dd[1], dd[5], 0xf0),
             r2 = _mm256_blend_ps(dd[2], dd[6], 0xf0), r3 = _mm256_blend_ps(dd[3], dd[7], 0xf0);
      const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
      const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
      const __m256 dx = _mm256_shuffle_ps(t0, t2, 0x44), dy = _mm256_shuffle_ps(t0, t2, 0xee),
                   dz = _mm256_shuffle_ps(t1, t3, 0x44);
      const __m256 len2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                                        _mm256_mul_ps(dz, dz));
      const __m256 len = _mm256_sqrt_ps(len2);
      const __m256 ok = _mm256_cmp_ps(len, _mm256_set1_ps(1e-12f), _CMP_GT_OQ);
      const __m256 c = _mm256_sub_ps(len, _mm256_loadu_ps(rest + k));
      const __m256 negC = _mm256_sub_ps(_mm256_setzero_ps(), c);
      const __m256 safeLen =
          _mm256_or_ps(_mm256_and_ps(ok, len), _mm256_andnot_ps(ok, _mm256_set1_ps(1.0f)));
      const __m256 sv = _mm256_and_ps(ok, _mm256_div_ps(negC, safeLen));
      if constexpr (kLambda)
        _mm256_storeu_ps(lambda + k,
                         _mm256_and_ps(ok, _mm256_mul_ps(negC, _mm256_loadu_ps(invDenom + k))));
      const __m256 sa = _mm256_mul_ps(sv, _mm256_loadu_ps(ka + k));
      const __m256 sb = _mm256_mul_ps(sv, _mm256_loadu_ps(kb + k));
      // Each half duplicated: lanes 0-3 (constraints 0-3) and lanes 4-7 (constraints 4-7).
      const __m256 saLo = _mm256_permute2f128_ps(sa, sa, 0x00);
      const __m256 saHi = _mm256_permute2f128_ps(sa, sa, 0x11);
      const __m256 sbLo = _mm256_permute2f128_ps(sb, sb, 0x00);
      const __m256 sbHi = _mm256_permute2f128_ps(sb, sb, 0x11);
      const __m256 sa8[8] = {_mm256_permute_ps(saLo, 0x00), _mm256_permute_ps(saLo, 0x55),
                             _mm256_permute_ps(saLo, 0xaa), _mm256_permute_ps(saLo, 0xff),
                             _mm256_permute_ps(saHi, 0x00), _mm256_permute_ps(saHi, 0x55),
                             _mm256_permute_ps(saHi, 0xaa), _mm256_permute_ps(saHi, 0xff)};
      const __m256 sb8[8] = {_mm256_permute_ps(sbLo, 0x00), _mm256_permute_ps(sbLo, 0x55),
                             _mm256_permute_ps(sbLo, 0xaa), _mm256_permute_ps(sbLo, 0xff),
                             _mm256_permute_ps(sbHi, 0x00), _mm256_permute_ps(sbHi, 0x55),
                             _mm256_permute_ps(sbHi, 0xaa), _mm256_permute_ps(sbHi, 0xff)};
      for (int j = 0; j < 8; ++j) {
        _mm256_store_ps(pa[j], _mm256_add_ps(_mm256_load_ps(pa[j]), _mm256_mul_ps(sa8[j], dd[j])));
        _mm256_store_ps(pb[j], _mm256_sub_ps(_mm256_load_ps(pb[j]), _mm256_mul_ps(sb8[j], dd[j])));
      }
    }
    for (; k + 4 <= end; k += 4) {
      float* pa[4];
      float* pb[4];
      __m256 dd[4];
      for (int j = 0; j < 4; ++j) {
        pa[j] = reinterpret_cast<float*>(ps + ia[k + j]);
        pb[j] = reinterpret_cast<float*>(ps + ib[k + j]);
        // (xa - xb, xa - xb): the x halves of both records, broadcast.
        dd[j] = _mm256_sub_ps(_mm256_broadcast_ps(reinterpret_cast<const __m128*>(pa[j])),
                              _mm256_broadcast_ps(reinterpret_cast<const __m128*>(pb[j])));
      }
      __m128 dx = _mm256_castps256_ps128(dd[0]), dy = _mm256_castps256_ps128(dd[1]),
             dz = _mm256_castps256_ps128(dd[2]), dw = _mm256_castps256_ps128(dd[3]);
      _MM_TRANSPOSE4_PS(dx, dy, dz, dw);
      const __m128 len2 =
          _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      const __m128 len = _mm_sqrt_ps(len2);
      const __m128 ok = _mm_cmpgt_ps(len, _mm_set1_ps(1e-12f));
      const __m128 c = _mm_sub_ps(len, _mm_loadu_ps(rest + k));
      const __m128 negC = _mm_sub_ps(_mm_setzero_ps(), c);
      const __m128 safeLen = _mm_or_ps(_mm_and_ps(ok, len), _mm_andnot_ps(ok, _mm_set1_ps(1.0f)));
      const __m128 s = _mm_and_ps(ok, _mm_div_ps(negC, safeLen));
      if constexpr (kLambda)
        _mm_storeu_ps(lambda + k, _mm_and_ps(ok, _mm_mul_ps(negC, _mm_loadu_ps(invDenom + k))));
      const __m128 sa = _mm_mul_ps(s, _mm_loadu_ps(ka + k));
      const __m128 sb = _mm_mul_ps(s, _mm_loadu_ps(kb + k));
      const __m256 sa2 = _mm256_insertf128_ps(_mm256_castps128_ps256(sa), sa, 1);
      const __m256 sb2 = _mm256_insertf128_ps(_mm256_castps128_ps256(sb), sb, 1);
      const __m256 sa8[4] = {_mm256_permute_ps(sa2, 0x00), _mm256_permute_ps(sa2, 0x55),
                             _mm256_permute_ps(sa2, 0xaa), _mm256_permute_ps(sa2, 0xff)};
      const __m256 sb8[4] = {_mm256_permute_ps(sb2, 0x00), _mm256_permute_ps(sb2, 0x55),
                             _mm256_permute_ps(sb2, 0xaa), _mm256_permute_ps(sb2, 0xff)};
      for (int j = 0; j < 4; ++j) {
        _mm256_store_ps(pa[j], _mm256_add_ps(_mm256_load_ps(pa[j]), _mm256_mul_ps(sa8[j], dd[j])));
        _mm256_store_ps(pb[j], _mm256_sub_ps(_mm256_load_ps(pb[j]), _mm256_mul_ps(sb8[j], dd[j])));
      }
    }
    for (; k < end; ++k) {
      SweepParticle& pa = *reinterpret_cast<SweepParticle*>(ps + ia[k]);
      SweepParticle& pb = *reinterpret_cast<SweepParticle*>(ps + ib[k]);
      const Eigen::Vector4f d = pa.x - pb.x;
      const float len = std::sqrt(d.dot(d));
      if (!(len > 1e-12f)) {
        if constexpr (kLambda) lambda[k] = 0.0f;
        continue;
      }
      const float c = len - rest[k];
      if constexpr (kLambda) lambda[k] = -c * invDenom[k];
      const float sc = -c / len;
      const Eigen::Vector4f da = (ka[k] * sc) * d, db = (kb[k] * sc) * d;
      pa.x += da;
      pa.corr += da;
      pb.x -= db;
      pb.corr -= db;
    }
  }
}
#endif

// The jobs [firstJob, endJob) in order, in the encoding the CPU allows.
void ParticleWorld::Impl::sweepJobs(std::uint32_t firstJob, std::uint32_t endJob) {
  for (std::uint32_t r = firstJob; r < endJob; ++r) {
    const std::uint32_t b = sweepRanges[r].begin, e = sweepRanges[r].end;
#if defined(CHIMERA_SWEEP_AVX)
    if (sweepAvx) {
      if (lastSubstep)
        sweepRangeAvx<true>(b, e);
      else
        sweepRangeAvx<false>(b, e);
      continue;
    }
#endif
    if (lastSubstep)
      sweepRange<true>(b, e);
    else
      sweepRange<false>(b, e);
  }
}

void ParticleWorld::Impl::solveDistances(float h) {
  if (hotDirty || h != hotH) rebuildDistanceHot(h);
  // No distance constraints (grains, rigid clusters): the copies below would move nothing, and
  // the sweep's 32 bytes per particle are never allocated.
  if (distances.empty()) return;
  const float invH2 = 1.0f / (h * h);
  // The sweep works on a padded copy holding each particle's position and correction in one
  // 32-byte record: one cache line per particle touched instead of two, and aligned 4-wide
  // arithmetic. The copies in and out are two linear passes; the sweep itself visits each
  // particle about 2 * links / particles times in scattered order, which is what costs.
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  sweep.resize(n);
  // Distances are the first corrections of a sub-step: corr is still zero here.
  // Without fast constraints the sweep does nothing and the copies would give x and the zero
  // corr back unchanged: skipped (a world of grains pays nothing here).
  if (!sweepSegments.empty()) {
    // In and out with one 16-byte access per record where the next particle's coordinates
    // follow (the four floats from x[i] read x[i + 1].x, masked to 0; the four written to
    // x[i] put a lane into x[i + 1].x, which the next iteration writes): the last particle of
    // a chunk goes by scalars, so a chunk reads and writes only its own particles.
    parallelFor(0, n, kCopyGrain, [this](std::uint32_t b, std::uint32_t e) {
      const float* __restrict src = x.data()->data();
      SweepParticle* __restrict dst = sweep.data();
      std::uint32_t i = b;
#if defined(__SSE2__)
      const __m128 mask = _mm_castsi128_ps(_mm_setr_epi32(-1, -1, -1, 0));
      for (; i + 1 < e; ++i) {
        _mm_store_ps(dst[i].x.data(), _mm_and_ps(mask, _mm_loadu_ps(src + 3 * std::size_t(i))));
        _mm_store_ps(dst[i].corr.data(), _mm_setzero_ps());
      }
#endif
      for (; i < e; ++i) {
        const std::size_t k = 3 * std::size_t(i);
        dst[i].x = Eigen::Vector4f(src[k], src[k + 1], src[k + 2], 0.0f);
        dst[i].corr.setZero();
      }
    });
    // Phase by phase; the ranges of a phase touch disjoint particles.
    for (std::size_t p = 0; p + 1 < sweepPhases.size(); ++p) {
      const std::uint32_t r0 = sweepPhases[p], r1 = sweepPhases[p + 1];
      if (r1 - r0 == 1) {
        sweepJobs(r0, r1);
        continue;
      }
      parallelFor(r0, r1, 1, [this](std::uint32_t b, std::uint32_t e) { sweepJobs(b, e); });
    }
    parallelFor(0, n, kCopyGrain, [this](std::uint32_t b, std::uint32_t e) {
      float* __restrict xo = x.data()->data();
      float* __restrict co = corr.data()->data();
      const SweepParticle* __restrict src = sweep.data();
      std::uint32_t i = b;
#if defined(__SSE2__)
      for (; i + 1 < e; ++i) {
        _mm_storeu_ps(xo + 3 * std::size_t(i), _mm_load_ps(src[i].x.data()));
        _mm_storeu_ps(co + 3 * std::size_t(i), _mm_load_ps(src[i].corr.data()));
      }
#endif
      for (; i < e; ++i) {
        for (int c = 0; c < 3; ++c) {
          xo[3 * std::size_t(i) + c] = src[i].x[c];
          co[3 * std::size_t(i) + c] = src[i].corr[c];
        }
      }
    });
  }
  const std::size_t count = distances.size();
  if (!hotGeneral) return;
  // The rest (inequalities, breakable links) by the general projection, after the fast sweep.
  for (std::size_t k = 0; k < count; ++k) {
    DistanceC& d = distances[k];
    if (d.simple || d.broken) continue;  // the fast sweep's, or broken
    const std::uint32_t a = d.a, b = d.b;
    d.lambda = 0.0f;
    Vec3 da, db;
    const float c = solveDistance(x[a], w[a], x[b], w[b], d.rest, d.kind, d.compliance * invH2,
                                  d.lambda, da, db);
    hotLambda[k] = d.lambda;
    move(a, da);
    move(b, db);
    const float force = std::fabs(d.lambda) * invH2;
    const float strain = d.rest > 0.0f ? std::fabs(c) / d.rest : 0.0f;
    if (force > d.breakForce || strain > d.breakStrain) {
      d.broken = true;
      const std::uint32_t dense = owner[a];
      const GroupRec& g = groups[dense];
      broken.push_back({handleOf(dense), d.defIndex, a - g.particles.first, b - g.particles.first,
                        force, strain});
    }
  }
}

}  // namespace chimera::pbd
