// Contact solver: pre-stabilisation, position contacts with friction, the velocity pass.
#include <algorithm>
#include <cmath>

#include <chimera/pbd/projections.h>

#include "energy_guard.h"
#include "world_state.h"

namespace chimera::pbd {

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

// Materials combine as in Bullet (btManifoldResult): friction and restitution multiply,
// friction clamped to 10. The same pair then behaves the same in both representations.
float combineFriction(float a, float b) {
  return std::min(a * b, 10.0f);
}
float combineRestitution(float a, float b) {
  return a * b;
}

// Most candidate pairs are not touching in a given sweep: the squared distance rules them out
// without the square root. The factor keeps the test conservative under rounding (|x|^2 and s^2
// are each within a few ulp), so every pair it skips has sqrt(sq) > s, pen < 0, and was skipped
// before too: the results are bit-identical.
inline bool clearlyApart(float squaredDistance, float contactDistance) {
  return squaredDistance > contactDistance * contactDistance * 1.0001f;
}

}  // namespace

// Moves positions only: velocities come from the sub-steps' corrections, so nothing done
// here can add energy. Shape matching between the sweeps lets a rigid cluster leave an overlap
// as a whole instead of being squashed against it; a deformable body (distance links or soft
// shape matching, nothing pinned) is moved as a whole too, by the rigid motion closest to what
// the contacts asked (fitGroupToStart). Pushing only its overlapping particles out would store
// the overlap in its links, and the sub-steps would turn that into kinetic energy: a brick
// switched to particles while a ball still overlapped it by 7 cm left at 16 m/s, 7 m/s faster
// than the ball (src/README.md, "Energy").
void ParticleWorld::Impl::preStabilize() {
  if (preMoved.size() < groups.size()) preMoved.resize(groups.size(), 0);
  // Pairs of two grains (kLoose) are left to the sub-steps: their overlap at a sub-step's start
  // is resolved without velocity there too (separate()), and a grain has no links in which a
  // squashed overlap could be stored. Sweeping them here made a settling pile cost 32 full
  // sweeps per step (tests/bench/README.md, "Particle contacts").
  preSlots.clear();
  if (settings.preStabilizationIterations > 0)
    for (std::uint32_t slot = 0; slot < pairs.size(); ++slot)
      if (((particleFlags[pairs[slot].a] & particleFlags[pairs[slot].b]) & kLoose) == 0) preSlots.push_back(slot);
  for (int it = 0; it < settings.preStabilizationIterations; ++it) {
    if (it > 0) solveShapes();
    float deepest = 0.0f;
    for (const std::uint32_t slot : preSlots) {
      const detail::CandidatePair& p = pairs[slot];
      const float ws = w[p.a] + w[p.b];
      const Vec3 d = x[p.a] - x[p.b];
      const float sq = d.squaredNorm();
      if (clearlyApart(sq, radius[p.a] + radius[p.b])) continue;
      const float len = std::sqrt(sq);  // = d.norm(), bit for bit
      const float pen = radius[p.a] + radius[p.b] - len;
      if (pen <= 0.0f || ws <= 0.0f) continue;
      deepest = std::max(deepest, pen);
      const Vec3 n = len > 1e-12f ? Vec3(d / len) : Vec3::UnitY();
      preStabilizeRigidly(p.a);
      preStabilizeRigidly(p.b);
      x[p.a] += (pen * w[p.a] / ws) * n;
      x[p.b] -= (pen * w[p.b] / ws) * n;
    }
    for (const StaticCandidate& s : statics) {
      const Collider& col = colliders[s.collider].collider;
      const SurfacePoint sp = closestSurface(col, col.pose, x[s.particle], radius[s.particle]);
      const float pen = radius[s.particle] - sp.distance;
      if (pen <= 0.0f) continue;
      deepest = std::max(deepest, pen);
      preStabilizeRigidly(s.particle);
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
      preStabilizeRigidly(c.particle);
      x[c.particle] += pen * sp.normal;
    }
    for (std::uint32_t g : preMovedGroups) {
      fitGroupToStart(g);
      preMoved[g] = 0;
    }
    preMovedGroups.clear();
    if (deepest <= settings.preStabilizationTolerance) break;
  }
}

// Marks the deformable group of particle i (about to be moved) for a rigid fit at the end of
// the sweep, and keeps its positions from before the sweep in xHome (free until predict()): a
// group with links or soft shape matching, not a rigid cluster (shape matching moves those),
// and with every particle free (a pinned or attached body keeps the sweep's moves).
void ParticleWorld::Impl::preStabilizeRigidly(std::uint32_t i) {
  if (rigidOf[i] != kNone || (particleFlags[i] & kMayFit) == 0) return;
  const std::uint32_t g = owner[i];
  if (preMoved[g] != 0) return;
  const GroupRec& rec = groups[g];
  if (rec.distances.count == 0 && rec.shapes.count == 0 && rec.volumes.count == 0) return;
  if (rec.attachments.count > 0 || rec.quarantined) return;
  const Range r = rec.particles;
  for (std::uint32_t k = r.first; k < r.end(); ++k)
    if (w[k] <= 0.0f) return;
  for (const ProxyAttachC& a : proxyAttachments)
    if (a.owner == g) return;
  preMoved[g] = 1;
  preMovedGroups.push_back(g);
  std::copy(x.begin() + r.first, x.begin() + r.end(), xHome.begin() + r.first);
}

// Replaces the sweep's moves of the group's particles by one rigid motion of the whole group
// (marked by preStabilizeRigidly). The translation is the mean
// move of the particles that moved (mass-weighted), so a body resting its face on an overlap
// leaves it in one sweep; the rotation is that of the polar decomposition of the moved
// positions against the old ones (shape matching, Mueller et al. 2005).
void ParticleWorld::Impl::fitGroupToStart(std::uint32_t g) {
  const Range r = groups[g].particles;
  double total = 0.0, movedMass = 0.0;
  Eigen::Vector3d c0 = Eigen::Vector3d::Zero(), c1 = Eigen::Vector3d::Zero();
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  for (std::uint32_t i = r.first; i < r.end(); ++i) {
    total += mass[i];
    c0 += double(mass[i]) * xHome[i].cast<double>();
    c1 += double(mass[i]) * x[i].cast<double>();
    if (x[i] != xHome[i]) {
      movedMass += mass[i];
      shift += double(mass[i]) * (x[i] - xHome[i]).cast<double>();
    }
  }
  if (!(total > 0.0) || !(movedMass > 0.0)) return;
  c0 /= total;
  c1 /= total;
  Mat3 a = Mat3::Zero();
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    a += mass[i] * (x[i] - c1.cast<float>()) * (xHome[i] - c0.cast<float>()).transpose();
  Quat q = Quat::Identity();
  extractRotation(a, q, 20);
  const Mat3 rot = q.toRotationMatrix();
  const Vec3 from = c0.cast<float>();
  const Vec3 to = (c0 + shift / movedMass).cast<float>();
  for (std::uint32_t i = r.first; i < r.end(); ++i) x[i] = to + rot * (xHome[i] - from);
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
  clearActive();
  // Static friction acts at position level on resting contacts only. In an impact the
  // position correction of a tangential displacement would change angular momentum by
  // dx x (v_a - v_b) (first order in h); the velocity pass's friction handles impacts.
  const float resting = restingSpeed(h);
  for (std::uint32_t slot = 0; slot < pairs.size(); ++slot) {
    const std::uint32_t a = pairs[slot].a, b = pairs[slot].b;
    const float ws = w[a] + w[b];
    if (ws <= 0.0f) continue;
    const Vec3 d = x[a] - x[b];
    const float sq = d.squaredNorm();
    if (clearlyApart(sq, radius[a] + radius[b])) continue;
    const float len = std::sqrt(sq);  // = d.norm(), bit for bit
    const float pen = radius[a] + radius[b] - len;
    if (pen <= 0.0f) continue;
    // Coincident particles of two groups: separate them along +Y, deterministically.
    const Vec3 n = len > 1e-12f ? Vec3(d / len) : Vec3::UnitY();
    const float sa = w[a] / ws, sb = w[b] / ws;
    const float old = std::clamp(radius[a] + radius[b] - (xHome[a] - xHome[b]).norm(), 0.0f, pen);
    separate(a, (pen * sa) * n, (old * sa) * n);
    separate(b, (-pen * sb) * n, (-old * sb) * n);
    const Material& ma = materialOf(a);
    const Material& mb = materialOf(b);
    // The sub-step's relative motion that becomes velocity: from xHome (x* plus the moves that
    // resolved old overlaps, which give no velocity and so take no friction). From xPrev, the
    // tangential part of a velocity-free separation by other contacts counted as a slip to
    // stop, and static friction turned it into velocity: grains created overlapping a fifth
    // of their diameter gained 8.5 J (InitialOverlap.GrainsSeparateWithoutGainingEnergy).
    // Equal to xPrev wherever no old overlap was resolved.
    const Vec3 rel = (x[a] - xHome[a]) - (x[b] - xHome[b]);
    const Vec3 tangential = rel - n.dot(rel) * n;
    const float vnBefore = n.dot(vSub[a] - vSub[b]);
    Vec3 stick = Vec3::Zero();  // the static friction's impulse on a, N s
    if (std::fabs(vnBefore) <= resting &&
        tangential.norm() < combineFriction(ma.staticFriction, mb.staticFriction) * pen) {
      contactMove(a, -sa * tangential);
      contactMove(b, sb * tangential);
      stick = -tangential / (h * ws);
    }
    pushActive({a, b, n, n.dot(vSub[a] - vSub[b]),
                combineRestitution(ma.restitution, mb.restitution),
                combineFriction(ma.kineticFriction, mb.kineticFriction), (pen - old) / (h * ws),
                0.0f, Vec3::Zero(), slot, kNone, pen, stick});
  }
  // Static geometry: particles of rigid clusters before the proxies (the cluster takes a
  // proxy's correction as one body), the others after them (when there are proxies), so a
  // particle a rigid proxy presses into the ground (the body's share of the correction goes to
  // Bullet as an impulse) ends the sweep out of the ground.
  auto staticContact = [&](std::uint32_t k) {
    const StaticCandidate& s = statics[k];
    const std::uint32_t i = s.particle;
    const Collider& col = colliders[s.collider].collider;
    const SurfacePoint sp = closestSurface(col, col.pose, x[i], radius[i]);
    const float pen = radius[i] - sp.distance;
    if (pen <= 0.0f) return;
    const Vec3& n = sp.normal;
    // Separating faster than a resting contact yet still overlapping (what a rigid cluster's
    // impact left: the next sub-step's shape matching puts its contact particles back in): the
    // whole correction is position only (src/README.md, "The velocity pass"). Static geometry
    // only: between two bodies a move without velocity would change their angular momentum.
    const float old =
        n.dot(vSub[i]) > resting
            ? pen
            : std::clamp(radius[i] - closestSurface(col, col.pose, xHome[i], radius[i]).distance,
                         0.0f, pen);
    separate(i, pen * n, old * n);
    const Material& m = materialOf(i);
    const Vec3 rel = x[i] - xPrev[i];
    const Vec3 tangential = rel - n.dot(rel) * n;
    Vec3 stick = Vec3::Zero();
    if (std::fabs(n.dot(vSub[i])) <= resting &&
        tangential.norm() < combineFriction(m.staticFriction, col.material.staticFriction) * pen) {
      contactMove(i, -tangential);
      stick = -tangential / (h * w[i]);
    }
    pushActive(
        {i, kNone, n, n.dot(vSub[i]), combineRestitution(m.restitution, col.material.restitution),
         combineFriction(m.kineticFriction, col.material.kineticFriction), (pen - old) / (h * w[i]),
         0.0f, Vec3::Zero(), static_cast<std::uint32_t>(pairs.size()) + k, kNone, pen, stick});
  };
  const bool split = !proxyCands.empty();
  for (std::uint32_t k = 0; k < statics.size(); ++k)
    if (!split || rigidOf[statics[k].particle] != kNone) staticContact(k);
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
    // Both sides take the positional impulse at the particle's corrected position, where the
    // velocity pass will see it on a rigid cluster.
    proxyCorrection(pr, x[i], (-(pen - old) / ws) * n, h);
    const Material& m = materialOf(i);
    const Vec3 rel = (x[i] - xPrev[i]) - h * proxyVelocity(pr, point);
    const Vec3 tangential = rel - n.dot(rel) * n;
    const float vnBefore = n.dot(vSub[i] - proxyVelocity(pr, point));
    Vec3 stick = Vec3::Zero();
    if (std::fabs(vnBefore) <= resting &&
        tangential.norm() < combineFriction(m.staticFriction, pr.material.staticFriction) * pen &&
        tangential.norm() > 0.0f) {
      const float wt = w[i] + proxyInverseMass(pr, point, tangential.normalized());
      contactMove(i, (-w[i] / wt) * tangential);
      proxyCorrection(pr, x[i], tangential / wt, h);
      stick = -tangential / (h * wt);
    }
    pushActive({i, kNone, n, vnBefore, combineRestitution(m.restitution, pr.material.restitution),
                combineFriction(m.kineticFriction, pr.material.kineticFriction),
                (pen - old) / (h * ws), 0.0f, Vec3::Zero(), proxyBase + k, c.proxy, pen, stick});
  }
  if (split)
    for (std::uint32_t k = 0; k < statics.size(); ++k)
      if (rigidOf[statics[k].particle] == kNone) staticContact(k);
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

  // Approach velocities for restitution: the velocities the bodies had at the start of the
  // sub-step, evaluated at the contact's current point and normal (Mueller et al. 2020, the
  // pre-update velocity v~). With the same point and normal as the impulses below, a single
  // contact with e = 1 then keeps the kinetic energy exactly: the impulse j = -(1 + e) v~_n / w
  // changes it by (e^2 - 1) v~_n^2 / (2 w) <= 0.
  auto pointVelocityBefore = [&](std::uint32_t i) -> Vec3 {
    const std::uint32_t r = rigidOf[i];
    if (r == kNone || groups[owner[i]].quarantined) return vSub[i];
    const RigidBodyState& b = bodies[r];
    return b.vStart + b.omegaStart.cross(x[i] - b.c);
  };
  for (ActiveContact& ct : active) {
    Vec3 rel = pointVelocityBefore(ct.a);
    if (ct.b != kNone) rel -= pointVelocityBefore(ct.b);
    if (ct.proxy != kNone) {
      const ProxyRec& pr = proxies[ct.proxy];
      rel -= pr.vStart + pr.omegaStart.cross(x[ct.a] - pr.pose.position);
    }
    ct.vnBefore = ct.n.dot(rel);
  }

  if (!active.empty()) {
    islandsOfContacts();
    snapshotIslands(h);
    bodyContacts.assign(shapes.size(), 0u);
    for (const ActiveContact& ct : active) {
      if (rigidOf[ct.a] != kNone) ++bodyContacts[rigidOf[ct.a]];
      if (ct.b != kNone && rigidOf[ct.b] != kNone) ++bodyContacts[rigidOf[ct.b]];
    }
    auto split = [&](const ActiveContact& ct) {
      std::uint32_t k = 1;
      if (rigidOf[ct.a] != kNone) k = std::max(k, bodyContacts[rigidOf[ct.a]]);
      if (ct.b != kNone && rigidOf[ct.b] != kNone) k = std::max(k, bodyContacts[rigidOf[ct.b]]);
      return static_cast<float>(k);
    };
    for (ActiveContact& ct : active) {
      const std::uint32_t k = warmIndex[ct.slot];
      if (k >= warmPrev.size() || warmPrev[k].slot != ct.slot || std::fabs(ct.vnBefore) > threshold)
        continue;
      const WarmContact& warm = warmPrev[k];
      ct.normalImpulse = std::max(warm.normal, -ct.positionImpulse);
      const float limit =
          ct.kineticFriction * std::max(ct.positionImpulse + ct.normalImpulse, 0.0f);
      Vec3 f = warm.friction - ct.n.dot(warm.friction) * ct.n;
      if (f.norm() > limit) f *= limit / f.norm();
      ct.frictionImpulse = f;
      const Vec3 impulse = ct.normalImpulse * ct.n + f;
      applyImpulse(ct.a, impulse);
      if (ct.b != kNone) applyImpulse(ct.b, -impulse);
      if (ct.proxy != kNone) proxyImpulse(proxies[ct.proxy], x[ct.a], -impulse);
    }
    auto solve = [&](const std::vector<std::uint8_t>* only, bool elastic) {
      for (int it = 0; it < kMaxVelocityIterations; ++it) {
        float largestChange = 0.0f;
        // Symmetric Gauss-Seidel: alternate the sweep direction, so that no contact order is
        // favoured (one-way sweeps lean a stack toward the side solved first).
        for (std::size_t q = 0; q < active.size(); ++q) {
          const std::size_t index = it % 2 == 0 ? q : active.size() - 1 - q;
          if (only && !(*only)[contactIsland[index]]) continue;
          ActiveContact& ct = active[index];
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
            const float target =
                elastic && -ct.vnBefore > threshold ? -ct.restitution * ct.vnBefore : 0.0f;
            const float wn = inverseMass(ct.n);
            const float share = target > 0.0f ? split(ct) : 1.0f;
            if (wn > 0.0f) {
              // Accumulated and clamped: the velocity pass may take back the push of the
              // position correction but never pull (no adhesion). At a bounce a rigid
              // cluster's contact takes 1/k of its correction, k the cluster's contacts (mass
              // splitting, Tonge et al. 2012): full corrections made the sweeps overshoot each
              // other and a flat landing on 16 contacts was 6 % short of e v after 32 sweeps.
              const float total =
                  std::max(ct.normalImpulse + (target - ct.n.dot(relative())) / (wn * share),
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
    };
    solve(nullptr, true);
    guardIslandEnergy(solve);
  }

  // Geometric growth, as the candidates' arrays: no allocation in steady steps.
  if (active.size() > warmPrev.capacity())
    warmPrev.reserve(std::max(active.size(), 2 * warmPrev.capacity()));
  warmPrev.clear();
  for (std::uint32_t q = 0; q < active.size(); ++q) {
    const ActiveContact& ct = active[q];
    warmPrev.push_back({ct.slot, ct.normalImpulse, ct.frictionImpulse});
    warmIndex[ct.slot] = q;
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

}  // namespace chimera::pbd
