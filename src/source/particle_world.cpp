// The XPBD particle world.
//
// Design. Particles live in flat arrays, one per attribute, and each group owns a contiguous
// range of them; constraints live in arrays by type, each group owning a contiguous range too,
// in group creation order. Removing a group erases its ranges and shifts the indices of the
// groups after it, so sweeps stay sequential and the order of every loop depends only on the
// order of the user's calls: the solver is deterministic by construction.
//
// A step of length dt:
//   1. find contact candidates once (spatial hash for particle pairs, all colliders for
//      particles), with a margin of |v| dt so they stay valid for the whole step;
//   2. pre-stabilise: push initial overlaps apart moving x only, so no velocity is created
//      (Macklin et al. 2014, section 4.1) and overlapping input cannot gain energy;
//   3. n sub-steps of one iteration each (Macklin et al. 2019):
//      predict x += h v + h^2 g / 2 (exact for constant acceleration, so free flight follows the
//      analytic parabola); internal constraints (XPBD); shape matching; contacts with
//      position-level friction; v = (x - x*) / h + h g / 2; velocity pass;
//   4. check every group for non-finite values and quarantine the ones that have them.
//
// The velocity pass (Mueller et al. 2020) sets the normal velocity of each contact to -e times
// its value at the start of the sub-step (0 below a threshold, so resting contacts stay quiet).
// Rigid clusters (shape matching with stiffness 1) take part as rigid bodies: their particle
// velocities are projected onto the rigid field V + omega x r (which keeps linear and angular
// momentum) and contact impulses act on V and omega through the generalised inverse mass
// 1/M + (r x n)^T I^-1 (r x n). A bounce then turns the whole cluster around, as a rigid body
// would, instead of only the particles that touch the ground.
#include <chimera/pbd/particle_world.h>

#include <Eigen/Eigenvalues>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <algorithm>
#include <bit>
#include <cmath>
#include <numeric>
#include <utility>

#include "spatial_hash.h"
#include "validate.h"
#include "world_state.h"

namespace chimera::pbd {

using detail::fail;
using detail::requireFinite;
using detail::requireNonNegative;
using detail::requirePositive;

namespace {

// Sweeps of the velocity pass (alternating direction, warm-started), until no contact's
// velocity changes by more than kVelocityTolerance in a sweep. Resting contacts, warm-started,
// settle in a few; an impact of a rigid cluster on many coplanar contacts takes ~30 (each
// impulse at a corner mostly spins the body, which the next contact undoes). Contacts between
// free particles have no such coupling: they take part in the first kMinVelocityIterations
// sweeps only, so a granular pile does not pay for the rigid bodies' convergence.
constexpr int kMinVelocityIterations = 2;
constexpr int kMaxVelocityIterations = 32;
constexpr float kVelocityTolerance = 1e-3f;  // m/s

float combineFriction(float a, float b) {
  return std::sqrt(a * b);
}
float combineRestitution(float a, float b) {
  return std::max(a, b);
}

// Inverse of a symmetric positive semi-definite inertia; directions without inertia (a
// collinear cluster's axis) get none, instead of infinities.
Mat3 safeInverseInertia(const Mat3& inertia) {
  Eigen::SelfAdjointEigenSolver<Mat3> eig(inertia);
  const Vec3 ev = eig.eigenvalues();
  const float cutoff = std::max(ev.maxCoeff(), 0.0f) * 1e-6f;
  Vec3 inv = Vec3::Zero();
  for (int k = 0; k < 3; ++k) inv[k] = ev[k] > cutoff && ev[k] > 0.0f ? 1.0f / ev[k] : 0.0f;
  return eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The step

// Moves positions only: velocities come from the sub-steps' corrections, so nothing done
// here can add energy. Shape matching between the sweeps lets a rigid cluster leave an overlap
// as a whole instead of being squashed against it.
void ParticleWorld::Impl::preStabilize() {
  for (int it = 0; it < settings.preStabilizationIterations; ++it) {
    if (it > 0) solveShapes();
    float deepest = 0.0f;
    for (const detail::CandidatePair& p : pairs) {
      const float ws = w[p.a] + w[p.b];
      const Vec3 d = x[p.a] - x[p.b];
      const float len = d.norm();
      const float pen = radius[p.a] + radius[p.b] - len;
      if (pen <= 0.0f || ws <= 0.0f) continue;
      deepest = std::max(deepest, pen);
      const Vec3 n = len > 1e-12f ? Vec3(d / len) : Vec3::UnitY();
      x[p.a] += (pen * w[p.a] / ws) * n;
      x[p.b] -= (pen * w[p.b] / ws) * n;
    }
    for (const StaticCandidate& s : statics) {
      const Collider& col = colliders[s.collider].collider;
      const SurfacePoint sp = closestSurface(col, col.pose, x[s.particle], radius[s.particle]);
      const float pen = radius[s.particle] - sp.distance;
      if (pen <= 0.0f) continue;
      deepest = std::max(deepest, pen);
      x[s.particle] += pen * sp.normal;
    }
    // Bodies simulated elsewhere are not moved here: the particles leave them.
    for (const ProxyCandidate& c : proxyCands) {
      const ProxyRec& pr = proxies[c.proxy];
      const SurfacePoint sp = closestSurface(
          pr.shapes[c.shape], worldPose(pr.pose, pr.shapes[c.shape].pose), x[c.particle]);
      const float pen = radius[c.particle] - sp.distance;
      if (pen <= 0.0f) continue;
      deepest = std::max(deepest, pen);
      x[c.particle] += pen * sp.normal;
    }
    if (deepest <= settings.preStabilizationTolerance) break;
  }
}

void ParticleWorld::Impl::measureBody(std::uint32_t k) {
  const ShapeC& s = shapes[k];
  RigidBodyState& b = bodies[k];
  const Vec3 origin = x[shapeIdx[s.members.first]];  // small offsets: less rounding
  Vec3 c = Vec3::Zero();
  for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
    const std::uint32_t i = shapeIdx[j];
    if (rigidOf[i] == k) c += mass[i] * (x[i] - origin);
  }
  b.c = origin + c / b.mass;
  b.inertia = Mat3::Zero();
  for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
    const std::uint32_t i = shapeIdx[j];
    if (rigidOf[i] != k) continue;
    const Vec3 r = x[i] - b.c;
    b.inertia += mass[i] * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
  }
  b.invInertia = safeInverseInertia(b.inertia);
  if (!b.tracked) {
    b.momentum = Vec3::Zero();
    b.angularMomentum = Vec3::Zero();
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] != k) continue;
      b.momentum += mass[i] * v[i];
      b.angularMomentum += mass[i] * (x[i] - b.c).cross(v[i]);
    }
    b.tracked = true;
  }
}

bool ParticleWorld::Impl::isLiveBody(std::uint32_t k) const {
  return shapes[k].rigid && !groups[owner[shapeIdx[shapes[k].members.first]]].quarantined;
}

// Free particles: x += h v + h^2 g / 2. Particles of rigid clusters move as their body would:
// c += h V + h^2 g / 2 and a rotation by omega h about c, so free flight needs no correction.
// Proxies move with their velocities (the real body had gravity applied by its own world).
void ParticleWorld::Impl::advanceProxies(float h) {
  for (ProxyRec& pr : proxies) {
    if (!pr.alive) continue;
    pr.posePrev = pr.pose;
    pr.pose.position += h * pr.v;
    const float angle = pr.omega.norm() * h;
    if (angle > 0.0f)
      pr.pose.orientation =
          (Quat(Eigen::AngleAxisf(angle, pr.omega.normalized())) * pr.pose.orientation)
              .normalized();
    updateProxyInertia(pr);
  }
}

void ParticleWorld::Impl::predict(float h) {
  advanceProxies(h);
  const Vec3 dg = (0.5f * h * h) * settings.gravity;
  for (std::uint32_t k = 0; k < shapes.size(); ++k)
    if (isLiveBody(k)) measureBody(k);  // at the positions before the move
  // vSub and xHome serve contacts only: a step without contact candidates skips them.
  const bool contacts = !pairs.empty() || !statics.empty() || !proxyCands.empty();
  const std::size_t n = x.size();
  if (contacts) {
    std::copy(v.begin(), v.end(), vSub.begin());
    std::copy(x.begin(), x.end(), xHome.begin());
  }
  std::copy(x.begin(), x.end(), xPrev.begin());
  Vec3* __restrict px = x.data();
  const Vec3* __restrict pv = v.data();
  const float* __restrict pw = w.data();
  for (std::size_t i = 0; i < n; ++i)
    if (pw[i] > 0.0f) px[i] += h * pv[i] + dg;
  std::fill(corr.begin(), corr.end(), Vec3::Zero());
  for (std::uint32_t k = 0; k < shapes.size(); ++k) {
    if (!isLiveBody(k)) continue;
    RigidBodyState& b = bodies[k];
    b.v = b.momentum * b.invMass;
    b.omega = b.invInertia * b.angularMomentum;
    const float angle = b.omega.norm() * h;
    const Mat3 rot = angle > 0.0f ? Mat3(Eigen::AngleAxisf(angle, b.omega.normalized()))
                                  : Mat3(Mat3::Identity());
    const Vec3 move = h * b.v + dg;
    const ShapeC& s = shapes[k];
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] != k) continue;
      x[i] = b.c + move + rot * (xPrev[i] - b.c);
    }
  }
}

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

void ParticleWorld::Impl::rebuildDistanceHot(float h) {
  const float invH2 = 1.0f / (h * h);
  distanceHot.resize(distances.size());
  for (std::size_t k = 0; k < distances.size(); ++k) {
    const DistanceC& d = distances[k];
    const float denom = w[d.a] + w[d.b] + d.compliance * invH2;
    const float inv = denom > 0.0f ? 1.0f / denom : 0.0f;
    const bool starts =
        k == 0 || d.colour != distances[k - 1].colour || owner[d.a] != owner[distances[k - 1].a];
    distanceHot[k] = {
        d.a,          d.b, d.rest,   w[d.a] * inv,
        w[d.b] * inv, inv, d.lambda, (d.simple && !d.broken ? 1u : 0u) | (starts ? 2u : 0u)};
  }
  hotH = h;
  hotDirty = false;
}

void ParticleWorld::Impl::solveDistances(float h) {
  if (hotDirty || h != hotH) rebuildDistanceHot(h);
  const float invH2 = 1.0f / (h * h);
  // The sweep works on a padded copy holding each particle's position and correction in one
  // 32-byte record: one cache line per particle touched instead of two, and aligned 4-wide
  // arithmetic. The copies in and out are two linear passes; the sweep itself visits each
  // particle about 2 * links / particles times in scattered order, which is what costs.
  const std::size_t n = x.size();
  sweep.resize(n);
  // Distances are the first corrections of a sub-step: corr is still zero here.
  {
    const float* __restrict src = x.data()->data();
    SweepParticle* __restrict dst = sweep.data();
    for (std::size_t i = 0; i < n; ++i) {
      dst[i].x = Eigen::Vector4f(src[3 * i], src[3 * i + 1], src[3 * i + 2], 0.0f);
      dst[i].corr.setZero();
    }
  }
  SweepParticle* __restrict ps = sweep.data();
  DistanceHot* __restrict hot = distanceHot.data();
  const std::size_t count = distanceHot.size();
  bool general = false;
  for (std::size_t k = 0; k < count; ++k) {
    DistanceHot& hk = hot[k];
    if (!(hk.fast & 1u)) {
      general = true;
      continue;
    }
#if defined(__SSE2__)
    // Four constraints of one colour run share no particle: project them together, with one
    // square root and one division for all four (those bound the scalar loop's speed). Each
    // lane computes exactly what the scalar code below would.
    if (k + 3 < count && (hot[k + 1].fast & hot[k + 2].fast & hot[k + 3].fast & 1u) &&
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
  {
    float* __restrict xo = x.data()->data();
    float* __restrict co = corr.data()->data();
    const SweepParticle* __restrict src = sweep.data();
    for (std::size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        xo[3 * i + c] = src[i].x[c];
        co[3 * i + c] = src[i].corr[c];
      }
    }
  }
  if (!general) return;
  // The rest (inequalities, breakable links) by the general kernel, after the fast sweep.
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

void ParticleWorld::Impl::solveVolumes(float h) {
  const float invH2 = 1.0f / (h * h);
  for (VolumeC& vc : volumes) {
    vc.lambda = 0.0f;
    const Vec3 px[4] = {x[vc.p[0]], x[vc.p[1]], x[vc.p[2]], x[vc.p[3]]};
    const float pw[4] = {w[vc.p[0]], w[vc.p[1]], w[vc.p[2]], w[vc.p[3]]};
    Vec3 dx[4];
    solveVolume(px, pw, vc.rest, vc.compliance * invH2, vc.lambda, dx);
    for (int j = 0; j < 4; ++j) move(vc.p[j], dx[j]);
  }
}

// C = |x - target| (a distance constraint of rest length 0 to a kinematic point).
void ParticleWorld::Impl::solveAttachments(float h) {
  const float invH2 = 1.0f / (h * h);
  for (AttachC& a : attachments) {
    a.lambda = 0.0f;
    Vec3 dx, unused;
    solveDistance(x[a.particle], w[a.particle], a.target, 0.0f, 0.0f, DistanceKind::Equal,
                  a.compliance * invH2, a.lambda, dx, unused);
    move(a.particle, dx);
  }
}

// C = |x - (c + R l)|, two-way: the particle moves by its share, the body takes the rest as an
// impulse at the attachment point.
void ParticleWorld::Impl::solveProxyAttachments(float h) {
  const float invH2 = 1.0f / (h * h);
  for (ProxyAttachC& a : proxyAttachments) {
    a.lambda = 0.0f;
    ProxyRec& pr = proxies[a.proxy];
    const Vec3 target = pr.pose.position + pr.pose.orientation * a.local;
    const Vec3 d = x[a.particle] - target;
    const float len = d.norm();
    if (!(len > 1e-12f)) continue;
    const Vec3 n = d / len;
    const float wp = w[a.particle], wb = proxyInverseMass(pr, target, n);
    const float alphaTilde = a.compliance * invH2;
    const float denom = wp + wb + alphaTilde;
    if (denom <= 0.0f) continue;
    const float dlambda = (-len - alphaTilde * a.lambda) / denom;
    a.lambda += dlambda;
    move(a.particle, (wp * dlambda) * n);
    proxyCorrection(pr, target, -dlambda * n, h);
  }
}

void ParticleWorld::Impl::solveGenerals(float h) {
  const float invH2 = 1.0f / (h * h);
  for (GeneralC& gc : generals) {
    gc.lambda = 0.0f;
    const std::uint32_t m = gc.members.count;
    for (std::uint32_t j = 0; j < m; ++j) {
      const std::uint32_t i = generalIdx[gc.members.first + j];
      genX[j] = x[i];
      genGrad[j] = Vec3::Zero();
      genW[j] = w[i];
    }
    const float c =
        gc.evaluate(std::span<const Vec3>(genX.data(), m), std::span<Vec3>(genGrad.data(), m));
    const float dlambda = solveGeneral(std::span<const float>(genW.data(), m), c,
                                       std::span<const Vec3>(genGrad.data(), m), gc.inequality,
                                       gc.compliance * invH2, gc.lambda);
    for (std::uint32_t j = 0; j < m; ++j)
      move(generalIdx[gc.members.first + j], (genW[j] * dlambda) * genGrad[j]);
  }
}

// Shape matching (Mueller et al. 2005): goal g_i = c + R q_i, R the rotation part of
// A = sum m_i p_i q_i^T by warm-started robust extraction. In exact arithmetic the move
// d_i = k (g_i - x_i) changes neither the centroid nor the angular momentum. In single
// precision the centroid's rounding would shift every particle alike, a systematic drift of
// momentum (about 1e-4 relative per step), so the residual net translation and rotation of the
// d_i are removed explicitly: both are then conserved to rounding of the small d_i themselves.
void ParticleWorld::Impl::solveShapes() {
  for (ShapeC& s : shapes) {
    const std::uint32_t b = s.members.first, e = s.members.end();
    const Vec3 origin = x[shapeIdx[b]];  // offsets from a member keep the sums small
    Vec3 c = Vec3::Zero();
    for (std::uint32_t k = b; k < e; ++k) c += mass[shapeIdx[k]] * (x[shapeIdx[k]] - origin);
    c /= s.mass;
    Mat3 a = Mat3::Zero();
    for (std::uint32_t k = b; k < e; ++k)
      a += (mass[shapeIdx[k]] * (x[shapeIdx[k]] - origin - c)) * shapeRest[k].transpose();
    extractRotation(a, s.q, 20);
    const Mat3 r = s.q.toRotationMatrix();
    Vec3 meanMove = Vec3::Zero(), torque = Vec3::Zero();
    Mat3 inertia = Mat3::Zero();
    for (std::uint32_t k = b; k < e; ++k) {
      const std::uint32_t i = shapeIdx[k];
      const Vec3 p = x[i] - origin - c;
      const Vec3 d = s.stiffness * (r * shapeRest[k] - p);
      meanMove += mass[i] * d;
      torque += mass[i] * p.cross(d);
      inertia += mass[i] * (p.squaredNorm() * Mat3::Identity() - p * p.transpose());
    }
    meanMove /= s.mass;
    const Vec3 spin = safeInverseInertia(inertia) * torque;
    const std::uint32_t self = static_cast<std::uint32_t>(&s - shapes.data());
    for (std::uint32_t k = b; k < e; ++k) {
      const std::uint32_t i = shapeIdx[k];
      if (w[i] <= 0.0f) continue;
      const Vec3 p = x[i] - origin - c;
      const Vec3 d = s.stiffness * (r * shapeRest[k] - p);
      // A rigid body's own shape matching exerts no net impulse on it: its (rounding-level)
      // displacement stays out of the corrections the velocity pass turns into impulses.
      if (rigidOf[i] == self)
        x[i] += d - meanMove - spin.cross(p);
      else
        move(i, d - meanMove - spin.cross(p));
    }
  }
}

// Contacts: C = |xa - xb| - (ra + rb) >= 0 between particles of different groups, and
// C = distance(x) - r >= 0 against colliders. Overlap present at the start of the sub-step is
// resolved without velocity (see separate()). Static friction acts at position level
// (Macklin et al. 2014, section 6.1: a contact whose tangential displacement is below
// mu_s * depth sticks); kinetic friction acts in the velocity pass, bounded by mu_k times the
// contact's whole normal impulse (position correction plus velocity pass), as in Mueller et
// al. 2020. Doing the kinetic part at position level alone would see only the positional share
// of the normal impulse and brake too little.
void ParticleWorld::Impl::solveContacts(float h) {
  active.clear();
  // Static friction acts at position level on resting contacts only. In an impact the
  // position correction of a tangential displacement would change angular momentum by
  // dx x (v_a - v_b) (first order in h); the velocity pass's friction handles impacts.
  const float resting = restingSpeed(h);
  for (std::uint32_t slot = 0; slot < pairs.size(); ++slot) {
    const std::uint32_t a = pairs[slot].a, b = pairs[slot].b;
    const float ws = w[a] + w[b];
    if (ws <= 0.0f) continue;
    const Vec3 d = x[a] - x[b];
    const float len = d.norm();
    const float pen = radius[a] + radius[b] - len;
    if (pen <= 0.0f) continue;
    // Coincident particles of two groups: separate them along +Y, deterministically.
    const Vec3 n = len > 1e-12f ? Vec3(d / len) : Vec3::UnitY();
    const float sa = w[a] / ws, sb = w[b] / ws;
    const float old = std::clamp(radius[a] + radius[b] - (xHome[a] - xHome[b]).norm(), 0.0f, pen);
    separate(a, (pen * sa) * n, (old * sa) * n);
    separate(b, (-pen * sb) * n, (-old * sb) * n);
    const Material& ma = groups[owner[a]].material;
    const Material& mb = groups[owner[b]].material;
    const Vec3 rel = (x[a] - xPrev[a]) - (x[b] - xPrev[b]);
    const Vec3 tangential = rel - n.dot(rel) * n;
    const float vnBefore = n.dot(vSub[a] - vSub[b]);
    if (std::fabs(vnBefore) <= resting &&
        tangential.norm() < combineFriction(ma.staticFriction, mb.staticFriction) * pen) {
      move(a, -sa * tangential);
      move(b, sb * tangential);
    }
    active.push_back({a, b, n, n.dot(vSub[a] - vSub[b]),
                      combineRestitution(ma.restitution, mb.restitution),
                      combineFriction(ma.kineticFriction, mb.kineticFriction),
                      (pen - old) / (h * ws), 0.0f, Vec3::Zero(), slot, kNone});
  }
  for (std::uint32_t k = 0; k < statics.size(); ++k) {
    const StaticCandidate& s = statics[k];
    const std::uint32_t i = s.particle;
    const Collider& col = colliders[s.collider].collider;
    const SurfacePoint sp = closestSurface(col, col.pose, x[i], radius[i]);
    const float pen = radius[i] - sp.distance;
    if (pen <= 0.0f) continue;
    const Vec3& n = sp.normal;
    const float old = std::clamp(
        radius[i] - closestSurface(col, col.pose, xHome[i], radius[i]).distance, 0.0f, pen);
    separate(i, pen * n, old * n);
    const Material& m = groups[owner[i]].material;
    const Vec3 rel = x[i] - xPrev[i];
    const Vec3 tangential = rel - n.dot(rel) * n;
    if (std::fabs(n.dot(vSub[i])) <= resting &&
        tangential.norm() < combineFriction(m.staticFriction, col.material.staticFriction) * pen)
      move(i, -tangential);
    active.push_back(
        {i, kNone, n, n.dot(vSub[i]), combineRestitution(m.restitution, col.material.restitution),
         combineFriction(m.kineticFriction, col.material.kineticFriction), (pen - old) / (h * w[i]),
         0.0f, Vec3::Zero(), static_cast<std::uint32_t>(pairs.size()) + k, kNone});
  }
  // Particles against rigid proxies: a two-body contact. The particle moves by its share
  // w_p / (w_p + w_body) of the depth; the body's share becomes an impulse on it, so it
  // answers in the following sub-steps and the owner gets it back (Mueller et al. 2020).
  const std::uint32_t proxyBase = static_cast<std::uint32_t>(pairs.size() + statics.size());
  for (std::uint32_t k = 0; k < proxyCands.size(); ++k) {
    const ProxyCandidate& c = proxyCands[k];
    const std::uint32_t i = c.particle;
    ProxyRec& pr = proxies[c.proxy];
    const Collider& shape = pr.shapes[c.shape];
    const SurfacePoint sp = closestSurface(shape, worldPose(pr.pose, shape.pose), x[i]);
    const float pen = radius[i] - sp.distance;
    if (pen <= 0.0f) continue;
    const Vec3& n = sp.normal;
    // Impulses act at the particle's centre on both sides, so that they exert no net torque
    // (a particle has no rotation of its own).
    const Vec3 point = x[i];
    const float wb = proxyInverseMass(pr, point, n);
    const float ws = w[i] + wb;
    const float sa = w[i] / ws;
    const float oldDepth =
        radius[i] - closestSurface(shape, worldPose(pr.posePrev, shape.pose), xHome[i]).distance;
    const float old = std::clamp(oldDepth, 0.0f, pen);
    separate(i, (pen * sa) * n, (old * sa) * n);
    proxyCorrection(pr, point, (-(pen - old) / ws) * n, h);
    const Material& m = groups[owner[i]].material;
    const Vec3 rel = (x[i] - xPrev[i]) - h * proxyVelocity(pr, point);
    const Vec3 tangential = rel - n.dot(rel) * n;
    const float vnBefore = n.dot(vSub[i] - proxyVelocity(pr, point));
    if (std::fabs(vnBefore) <= resting &&
        tangential.norm() < combineFriction(m.staticFriction, pr.material.staticFriction) * pen &&
        tangential.norm() > 0.0f) {
      const float wt = w[i] + proxyInverseMass(pr, point, tangential.normalized());
      move(i, (-w[i] / wt) * tangential);
      proxyCorrection(pr, point, tangential / wt, h);
    }
    active.push_back({i, kNone, n, vnBefore,
                      combineRestitution(m.restitution, pr.material.restitution),
                      combineFriction(m.kineticFriction, pr.material.kineticFriction),
                      (pen - old) / (h * ws), 0.0f, Vec3::Zero(), proxyBase + k, c.proxy});
  }
}

void ParticleWorld::Impl::updateVelocities(float h) {
  // v = (x - x*) / h + h g / 2 with x - x* = h v + h^2 g / 2 + corrections, written so that
  // the rounding of x does not enter.
  const float invH = 1.0f / h;
  const Vec3 dv = h * settings.gravity;
  const float keep = std::max(0.0f, 1.0f - settings.linearDamping * h);
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (w[i] > 0.0f)
      v[i] = (v[i] + dv + corr[i] * invH) * keep;
    else
      v[i] = Vec3::Zero();
  }
}

void ParticleWorld::Impl::velocityPass(float h) {
  // Rigid clusters as bodies: momenta plus this sub-step's impulses.
  const float invH = 1.0f / h;
  for (std::uint32_t k = 0; k < shapes.size(); ++k) {
    if (!isLiveBody(k)) continue;
    RigidBodyState& b = bodies[k];
    measureBody(k);
    Vec3 impulse = Vec3::Zero(), angularImpulse = Vec3::Zero();
    const ShapeC& s = shapes[k];
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] != k) continue;
      const Vec3 j_i = (mass[i] * invH) * corr[i];
      impulse += j_i;
      angularImpulse += (x[i] - b.c).cross(j_i);
    }
    const float keep = std::max(0.0f, 1.0f - settings.linearDamping * h);
    b.momentum = (b.momentum + b.mass * h * settings.gravity + impulse) * keep;
    b.angularMomentum = (b.angularMomentum + angularImpulse) * keep;
    b.v = b.momentum * b.invMass;
    b.omega = b.invInertia * b.angularMomentum;
  }

  const float threshold = restingSpeed(h);
  auto pointVelocity = [&](std::uint32_t i) -> Vec3 {
    const std::uint32_t r = rigidOf[i];
    if (r == kNone || groups[owner[i]].quarantined) return v[i];
    const RigidBodyState& b = bodies[r];
    return b.v + b.omega.cross(x[i] - b.c);
  };
  auto inverseMassAlong = [&](std::uint32_t i, const Vec3& n) -> float {
    const std::uint32_t r = rigidOf[i];
    if (r == kNone || w[i] <= 0.0f) return w[i];
    const RigidBodyState& b = bodies[r];
    const Vec3 rn = (x[i] - b.c).cross(n);
    return b.invMass + rn.dot(b.invInertia * rn);
  };
  auto applyImpulse = [&](std::uint32_t i, const Vec3& impulse) {
    if (w[i] <= 0.0f) return;
    const std::uint32_t r = rigidOf[i];
    if (r == kNone) {
      v[i] += w[i] * impulse;
      return;
    }
    RigidBodyState& b = bodies[r];
    b.v += b.invMass * impulse;
    b.omega += b.invInertia * (x[i] - b.c).cross(impulse);
  };

  ++substepCount;
  if (!active.empty()) {
    // Warm start: contacts that were active in the previous sub-step begin from the impulses
    // they ended it with (within this sub-step's limits). Sequential impulses on a stack
    // converge slowly from zero, and the lean an unconverged pass leaves builds up.
    // Only resting contacts: a bounce's impulse happens once, and a separating contact keeps
    // its velocity (below), so neither may be replayed.
    for (ActiveContact& ct : active) {
      if (warmStamp[ct.slot] + 1 != substepCount || std::fabs(ct.vnBefore) > threshold) continue;
      ct.normalImpulse = std::max(warmNormal[ct.slot], -ct.positionImpulse);
      const float limit =
          ct.kineticFriction * std::max(ct.positionImpulse + ct.normalImpulse, 0.0f);
      Vec3 f = warmFriction[ct.slot] - ct.n.dot(warmFriction[ct.slot]) * ct.n;
      if (f.norm() > limit) f *= limit / f.norm();
      ct.frictionImpulse = f;
      const Vec3 impulse = ct.normalImpulse * ct.n + f;
      applyImpulse(ct.a, impulse);
      if (ct.b != kNone) applyImpulse(ct.b, -impulse);
      if (ct.proxy != kNone) proxyImpulse(proxies[ct.proxy], x[ct.a], -impulse);
    }
    for (int it = 0; it < kMaxVelocityIterations; ++it) {
      float largestChange = 0.0f;
      // Symmetric Gauss-Seidel: alternate the sweep direction, so that no contact order is
      // favoured (one-way sweeps lean a stack toward the side solved first).
      for (std::size_t q = 0; q < active.size(); ++q) {
        ActiveContact& ct = active[it % 2 == 0 ? q : active.size() - 1 - q];
        const bool pair = ct.b != kNone;
        if (it >= kMinVelocityIterations && rigidOf[ct.a] == kNone &&
            (!pair || rigidOf[ct.b] == kNone) && ct.proxy == kNone)
          continue;
        ProxyRec* body = ct.proxy != kNone ? &proxies[ct.proxy] : nullptr;
        const Vec3 point = x[ct.a];  // see solveContacts
        auto relative = [&] {
          Vec3 other = Vec3::Zero();
          if (pair) other = pointVelocity(ct.b);
          if (body) other = proxyVelocity(*body, point);
          return Vec3(pointVelocity(ct.a) - other);
        };
        auto inverseMass = [&](const Vec3& dir) {
          float other = 0.0f;
          if (pair) other = inverseMassAlong(ct.b, dir);
          if (body) other = proxyInverseMass(*body, point, dir);
          return inverseMassAlong(ct.a, dir) + other;
        };
        auto push = [&](const Vec3& impulse) {
          applyImpulse(ct.a, impulse);
          if (pair) applyImpulse(ct.b, -impulse);
          if (body) proxyImpulse(*body, point, -impulse);
        };
        // Normal: restitution (Mueller et al. 2020). A contact that was clearly separating at
        // the start of the sub-step keeps its normal velocity; slower ones (resting contacts,
        // rounding noise) are set to the target, which takes back any separation speed the
        // position correction gave them.
        if (ct.vnBefore <= threshold) {
          const float target = -ct.vnBefore > threshold ? -ct.restitution * ct.vnBefore : 0.0f;
          const float wn = inverseMass(ct.n);
          if (wn > 0.0f) {
            // Accumulated and clamped: the velocity pass may take back the push of the
            // position correction but never pull (no adhesion).
            const float total = std::max(ct.normalImpulse + (target - ct.n.dot(relative())) / wn,
                                         -ct.positionImpulse);
            push((total - ct.normalImpulse) * ct.n);
            largestChange = std::max(largestChange, std::fabs(total - ct.normalImpulse) * wn);
            ct.normalImpulse = total;
          }
        }
        // Kinetic friction: remove tangential velocity, at most mu_k times the normal impulse.
        const Vec3 vr = relative();
        const Vec3 vt = vr - ct.n.dot(vr) * ct.n;
        const float speed = vt.norm();
        if (speed > 0.0f) {
          const Vec3 t = vt / speed;
          const float wt = inverseMass(t);
          if (wt > 0.0f) {
            const float limit =
                ct.kineticFriction * std::max(ct.positionImpulse + ct.normalImpulse, 0.0f);
            Vec3 total = ct.frictionImpulse - (speed / wt) * t;
            const float mag = total.norm();
            if (mag > limit) total *= limit / mag;
            push(total - ct.frictionImpulse);
            largestChange = std::max(largestChange, (total - ct.frictionImpulse).norm() * wt);
            ct.frictionImpulse = total;
          }
        }
      }
      if (it + 1 >= kMinVelocityIterations && largestChange < kVelocityTolerance) break;
    }
  }

  for (const ActiveContact& ct : active) {
    warmNormal[ct.slot] = ct.normalImpulse;
    warmFriction[ct.slot] = ct.frictionImpulse;
    warmStamp[ct.slot] = substepCount;
  }

  for (std::uint32_t k = 0; k < shapes.size(); ++k) {
    if (!isLiveBody(k)) continue;
    RigidBodyState& b = bodies[k];
    const ShapeC& s = shapes[k];
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] == k) v[i] = b.v + b.omega.cross(x[i] - b.c);
    }
    b.momentum = b.mass * b.v;
    b.angularMomentum = b.inertia * b.omega;
  }
}

void ParticleWorld::Impl::substep(float h) {
  predict(h);
  solveDistances(h);
  solveVolumes(h);
  solveAttachments(h);
  solveProxyAttachments(h);
  solveGenerals(h);
  solveShapes();
  solveContacts(h);
  updateVelocities(h);
  velocityPass(h);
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

// ---------------------------------------------------------------------------------------------
// Public interface

ParticleWorld::ParticleWorld(const WorldSettings& s) : impl_(std::make_unique<Impl>()) {
  requireFinite("WorldSettings.gravity", s.gravity);
  if (s.substeps < 1) fail("WorldSettings.substeps must be >= 1, got ", s.substeps);
  requireNonNegative("WorldSettings.linearDamping", s.linearDamping);
  requireNonNegative("WorldSettings.restitutionThresholdFactor", s.restitutionThresholdFactor);
  requireNonNegative("WorldSettings.contactMargin", s.contactMargin);
  requireNonNegative("WorldSettings.preStabilizationTolerance", s.preStabilizationTolerance);
  if (s.preStabilizationIterations < 0)
    fail("WorldSettings.preStabilizationIterations must be >= 0, got ",
         s.preStabilizationIterations);
  impl_->settings = s;
}

ParticleWorld::~ParticleWorld() = default;
ParticleWorld::ParticleWorld(ParticleWorld&&) noexcept = default;
ParticleWorld& ParticleWorld::operator=(ParticleWorld&&) noexcept = default;

const WorldSettings& ParticleWorld::settings() const {
  return impl_->settings;
}

GroupHandle ParticleWorld::addGroup(const GroupDef& def) {
  return impl_->add(def);
}
void ParticleWorld::removeGroup(GroupHandle g) {
  impl_->remove(g);
}

bool ParticleWorld::contains(GroupHandle g) const {
  return g.index < impl_->slots.size() && impl_->slots[g.index].dense != kNone &&
         impl_->slots[g.index].generation == g.generation;
}

std::vector<GroupHandle> ParticleWorld::groups() const {
  std::vector<GroupHandle> out;
  out.reserve(impl_->groups.size());
  for (std::uint32_t k = 0; k < impl_->groups.size(); ++k) out.push_back(impl_->handleOf(k));
  return out;
}

ColliderHandle ParticleWorld::addCollider(const Collider& c) {
  impl_->validateCollider(c);
  Collider stored = c;
  stored.normal.normalize();
  stored.pose.orientation.normalize();
  std::uint32_t index;
  if (!impl_->freeColliders.empty()) {
    index = impl_->freeColliders.back();
    impl_->freeColliders.pop_back();
  } else {
    index = static_cast<std::uint32_t>(impl_->colliders.size());
    impl_->colliders.push_back({});
  }
  ColliderRec& rec = impl_->colliders[index];
  rec.collider = stored;
  rec.alive = true;
  return {index, rec.generation};
}

void ParticleWorld::removeCollider(ColliderHandle c) {
  ColliderRec& rec = impl_->colliderRec(c);
  rec.alive = false;
  ++rec.generation;
  impl_->freeColliders.push_back(c.index);
}

void ParticleWorld::setColliderPose(ColliderHandle c, const Pose& pose) {
  ColliderRec& rec = impl_->colliderRec(c);
  Collider moved = rec.collider;
  moved.pose = pose;
  impl_->validateCollider(moved);
  moved.pose.orientation.normalize();
  rec.collider = moved;
}

ProxyHandle ParticleWorld::addRigidProxy(const RigidProxyDef& def) {
  Impl& m = *impl_;
  if (def.shapes.empty()) fail("RigidProxyDef.shapes must not be empty");
  for (const Collider& c : def.shapes) m.validateCollider(c);
  if (!(std::isfinite(def.mass) && def.mass >= 0.0f))
    fail("RigidProxyDef.mass must be finite and >= 0 (0: kinematic), got ", def.mass);
  if (def.mass > 0.0f)
    for (int k = 0; k < 3; ++k) requirePositive("RigidProxyDef.inertia", def.inertia[k]);
  requireFinite("RigidProxyDef.pose.position", def.pose.position);
  if (!def.pose.orientation.coeffs().allFinite() || def.pose.orientation.norm() < 1e-6f)
    fail("RigidProxyDef.pose.orientation must be a finite non-zero quaternion");
  requireFinite("RigidProxyDef.linearVelocity", def.linearVelocity);
  requireFinite("RigidProxyDef.angularVelocity", def.angularVelocity);
  std::uint32_t index;
  if (!m.freeProxies.empty()) {
    index = m.freeProxies.back();
    m.freeProxies.pop_back();
  } else {
    index = static_cast<std::uint32_t>(m.proxies.size());
    m.proxies.push_back({});
  }
  ProxyRec& pr = m.proxies[index];
  pr.shapes = def.shapes;
  for (Collider& c : pr.shapes) {
    c.normal.normalize();
    c.pose.orientation.normalize();
    for (Eigen::Vector4f& plane : c.planes) plane /= plane.head<3>().norm();
  }
  pr.pose = {def.pose.position, def.pose.orientation.normalized()};
  pr.posePrev = pr.pose;
  pr.v = def.linearVelocity;
  pr.omega = def.angularVelocity;
  pr.invMass = pr.invMassBase = def.mass > 0.0f ? 1.0f / def.mass : 0.0f;
  pr.invInertiaLocal = pr.invInertiaBase =
      def.mass > 0.0f ? Vec3(def.inertia.cwiseInverse()) : Vec3::Zero();
  pr.material = def.material;
  pr.impulse = ProxyImpulse{};
  pr.alive = true;
  m.updateProxyInertia(pr);
  return {index, pr.generation};
}

void ParticleWorld::removeRigidProxy(ProxyHandle p) {
  Impl& m = *impl_;
  ProxyRec& pr = m.proxyRec(p);
  m.active.clear();
  std::erase_if(m.proxyAttachments, [&](const ProxyAttachC& a) { return a.proxy == p.index; });
  pr.alive = false;
  pr.shapes.clear();
  ++pr.generation;
  m.freeProxies.push_back(p.index);
}

void ParticleWorld::setRigidProxyState(ProxyHandle p, const Pose& pose, const Vec3& v,
                                       const Vec3& omega) {
  ProxyRec& pr = impl_->proxyRec(p);
  requireFinite("setRigidProxyState: pose.position", pose.position);
  if (!pose.orientation.coeffs().allFinite() || pose.orientation.norm() < 1e-6f)
    fail("setRigidProxyState: pose.orientation must be a finite non-zero quaternion");
  requireFinite("setRigidProxyState: linearVelocity", v);
  requireFinite("setRigidProxyState: angularVelocity", omega);
  pr.pose = {pose.position, pose.orientation.normalized()};
  pr.posePrev = pr.pose;
  pr.v = v;
  pr.omega = omega;
  impl_->updateProxyInertia(pr);
}

void ParticleWorld::setRigidProxyMassScale(ProxyHandle p, float scale) {
  ProxyRec& pr = impl_->proxyRec(p);
  if (!(std::isfinite(scale) && scale >= 1.0f))
    fail("setRigidProxyMassScale: scale must be finite and >= 1, got ", scale);
  pr.invMass = pr.invMassBase / scale;
  pr.invInertiaLocal = pr.invInertiaBase / scale;
  impl_->updateProxyInertia(pr);
}

std::uint32_t ParticleWorld::contactCount(GroupHandle g) const {
  const Impl& m = *impl_;
  const std::uint32_t dense = m.denseOf(g);
  std::uint32_t count = 0;
  for (const ActiveContact& c : m.active)
    count += (m.owner[c.a] == dense || (c.b != kNone && m.owner[c.b] == dense)) ? 1u : 0u;
  return count;
}

ProxyImpulse ParticleWorld::rigidProxyImpulse(ProxyHandle p) const {
  return impl_->proxyRec(p).impulse;
}
Pose ParticleWorld::rigidProxyPose(ProxyHandle p) const {
  return impl_->proxyRec(p).pose;
}
Vec3 ParticleWorld::rigidProxyLinearVelocity(ProxyHandle p) const {
  return impl_->proxyRec(p).v;
}
Vec3 ParticleWorld::rigidProxyAngularVelocity(ProxyHandle p) const {
  return impl_->proxyRec(p).omega;
}

std::uint32_t ParticleWorld::attachToProxy(GroupHandle g, std::uint32_t particle, ProxyHandle p,
                                           const Vec3& localPoint, float compliance) {
  Impl& m = *impl_;
  const std::uint32_t dense = m.denseOf(g);
  m.proxyRec(p);  // validates
  const GroupRec& rec = m.groups[dense];
  if (particle >= rec.particles.count)
    fail("attachToProxy: particle ", particle, " is out of range (the group has ",
         rec.particles.count, ")");
  requireFinite("attachToProxy: localPoint", localPoint);
  requireNonNegative("attachToProxy: compliance", compliance);
  std::uint32_t index = 0;
  for (const ProxyAttachC& a : m.proxyAttachments) index += a.owner == dense ? 1u : 0u;
  m.proxyAttachments.push_back(
      {rec.particles.first + particle, p.index, dense, localPoint, compliance, 0.0f});
  return index;
}

const StepReport& ParticleWorld::step(float dt) {
  // Below a microsecond, h^-2 in the XPBD terms overflows single precision's useful range.
  if (!(std::isfinite(dt) && dt >= 1e-6f))
    fail("step(dt): dt must be finite and >= 1e-6 s, got ", dt);
  Impl& m = *impl_;
  m.report.quarantined.clear();
  m.broken.clear();
  for (ProxyRec& pr : m.proxies) {
    pr.impulse = ProxyImpulse{};
    m.updateProxyInertia(pr);
  }
  std::copy(m.x.begin(), m.x.end(), m.xStart.begin());
  std::copy(m.v.begin(), m.v.end(), m.vStart.begin());
  const float h = dt / static_cast<float>(m.settings.substeps);
  m.lastH = h;
  m.findCandidates(dt);
  m.preStabilize();
  for (int s = 0; s < m.settings.substeps; ++s) m.substep(h);
  for (std::size_t k = 0; k < m.distanceHot.size(); ++k)
    m.distances[k].lambda = m.distanceHot[k].lambda;
  m.quarantineNonFinite();
  m.report.brokenLinks = std::span<const BrokenLink>(m.broken.data(), m.broken.size());
  m.report.particleContacts = static_cast<std::uint32_t>(m.pairs.size());
  std::uint32_t colliderContacts = 0;
  for (const ActiveContact& c : m.active) colliderContacts += c.b == kNone ? 1u : 0u;
  m.report.colliderContacts = colliderContacts;
  return m.report;
}

std::uint32_t ParticleWorld::particleCount(GroupHandle g) const {
  return impl_->group(g).particles.count;
}
std::uint32_t ParticleWorld::particleCount() const {
  return static_cast<std::uint32_t>(impl_->x.size());
}

std::span<const Vec3> ParticleWorld::positions(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->x.data() + r.first, r.count};
}
std::span<const Vec3> ParticleWorld::velocities(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->v.data() + r.first, r.count};
}
std::span<const float> ParticleWorld::masses(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->mass.data() + r.first, r.count};
}
std::span<const float> ParticleWorld::inverseMasses(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->w.data() + r.first, r.count};
}
std::span<const float> ParticleWorld::radii(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->radius.data() + r.first, r.count};
}

void ParticleWorld::setPositions(GroupHandle g, std::span<const Vec3> x) {
  GroupRec& rec = impl_->group(g);
  if (x.size() != rec.particles.count)
    fail("setPositions: got ", x.size(), " positions for a group of ", rec.particles.count);
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!x[i].allFinite()) fail("setPositions: x[", i, "] must be finite, got ", detail::str(x[i]));
  for (std::uint32_t k = 0; k < rec.particles.count; ++k) {
    const std::uint32_t i = rec.particles.first + k;
    impl_->x[i] = x[k];
    impl_->xPrev[i] = x[k];
    impl_->w[i] = impl_->invMass[i];
    impl_->hotDirty = true;
  }
  rec.quarantined = false;
  impl_->untrack(rec);
}

void ParticleWorld::setVelocities(GroupHandle g, std::span<const Vec3> v) {
  GroupRec& rec = impl_->group(g);
  if (v.size() != rec.particles.count)
    fail("setVelocities: got ", v.size(), " velocities for a group of ", rec.particles.count);
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!v[i].allFinite())
      fail("setVelocities: v[", i, "] must be finite, got ", detail::str(v[i]));
  for (std::uint32_t k = 0; k < rec.particles.count; ++k) {
    const std::uint32_t i = rec.particles.first + k;
    impl_->w[i] = impl_->invMass[i];
    impl_->hotDirty = true;
    impl_->v[i] = impl_->w[i] > 0.0f ? v[k] : Vec3::Zero();
  }
  rec.quarantined = false;
  impl_->untrack(rec);
}

void ParticleWorld::applyImpulse(GroupHandle g, std::uint32_t particle, const Vec3& impulse) {
  const GroupRec& rec = impl_->group(g);
  if (particle >= rec.particles.count)
    fail("applyImpulse: particle ", particle, " is out of range (the group has ",
         rec.particles.count, ")");
  requireFinite("applyImpulse: impulse", impulse);
  const std::uint32_t i = rec.particles.first + particle;
  impl_->v[i] += impl_->w[i] * impulse;
  impl_->untrack(rec);
}

void ParticleWorld::setAttachmentTarget(GroupHandle g, std::uint32_t attachment,
                                        const Vec3& target) {
  const GroupRec& rec = impl_->group(g);
  if (attachment >= rec.attachments.count)
    fail("setAttachmentTarget: attachment ", attachment, " is out of range (the group has ",
         rec.attachments.count, ")");
  requireFinite("setAttachmentTarget: target", target);
  impl_->attachments[rec.attachments.first + attachment].target = target;
}

bool ParticleWorld::isQuarantined(GroupHandle g) const {
  return impl_->group(g).quarantined;
}

float ParticleWorld::mass(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  float m = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i) m += impl_->mass[i];
  return m;
}

Vec3 ParticleWorld::centerOfMass(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  Vec3 c = Vec3::Zero();
  float m = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i) {
    c += impl_->mass[i] * impl_->x[i];
    m += impl_->mass[i];
  }
  return c / m;
}

Vec3 ParticleWorld::linearMomentum(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  Vec3 p = Vec3::Zero();
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) p += impl_->mass[i] * impl_->v[i];
  return p;
}

Vec3 ParticleWorld::angularMomentum(GroupHandle g, const Vec3& about) const {
  const Range r = impl_->group(g).particles;
  Vec3 l = Vec3::Zero();
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) l += impl_->mass[i] * (impl_->x[i] - about).cross(impl_->v[i]);
  return l;
}

Vec3 ParticleWorld::angularMomentum(GroupHandle g) const {
  return angularMomentum(g, centerOfMass(g));
}

float ParticleWorld::kineticEnergy(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  float e = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) e += 0.5f * impl_->mass[i] * impl_->v[i].squaredNorm();
  return e;
}

Aabb ParticleWorld::bounds(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  Aabb box;
  for (std::uint32_t i = r.first; i < r.end(); ++i) {
    const Vec3 rad = Vec3::Constant(impl_->radius[i]);
    box.min = box.min.cwiseMin(impl_->x[i] - rad);
    box.max = box.max.cwiseMax(impl_->x[i] + rad);
  }
  return box;
}

float ParticleWorld::distanceForce(GroupHandle g, std::uint32_t constraint) const {
  const GroupRec& rec = impl_->group(g);
  if (constraint >= rec.distances.count)
    fail("distanceForce: constraint ", constraint, " is out of range (the group has ",
         rec.distances.count, ")");
  return std::fabs(impl_->distances[impl_->distanceSlot[rec.distances.first + constraint]].lambda) /
         (impl_->lastH * impl_->lastH);
}

bool ParticleWorld::isBroken(GroupHandle g, std::uint32_t constraint) const {
  const GroupRec& rec = impl_->group(g);
  if (constraint >= rec.distances.count)
    fail("isBroken: constraint ", constraint, " is out of range (the group has ",
         rec.distances.count, ")");
  return impl_->distances[impl_->distanceSlot[rec.distances.first + constraint]].broken;
}

Quat ParticleWorld::shapeMatchRotation(GroupHandle g, std::uint32_t cluster) const {
  const GroupRec& rec = impl_->group(g);
  if (cluster >= rec.shapes.count)
    fail("shapeMatchRotation: cluster ", cluster, " is out of range (the group has ",
         rec.shapes.count, ")");
  return impl_->shapes[rec.shapes.first + cluster].q;
}

float ParticleWorld::shapeMatchResidual(GroupHandle g, std::uint32_t cluster) const {
  const GroupRec& rec = impl_->group(g);
  if (cluster >= rec.shapes.count)
    fail("shapeMatchResidual: cluster ", cluster, " is out of range (the group has ",
         rec.shapes.count, ")");
  const Impl& m = *impl_;
  const ShapeC& s = m.shapes[rec.shapes.first + cluster];
  Vec3 c = Vec3::Zero();
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k)
    c += m.mass[m.shapeIdx[k]] * m.x[m.shapeIdx[k]];
  c /= s.mass;
  Mat3 a = Mat3::Zero();
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k)
    a += (m.mass[m.shapeIdx[k]] * (m.x[m.shapeIdx[k]] - c)) * m.shapeRest[k].transpose();
  Quat q = s.q;
  extractRotation(a, q, 50);
  const Mat3 r = q.toRotationMatrix();
  float residual = 0.0f;
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k) {
    const std::uint32_t i = m.shapeIdx[k];
    residual += m.mass[i] * (m.x[i] - (c + r * m.shapeRest[k])).squaredNorm();
  }
  return residual;
}

}  // namespace chimera::pbd
