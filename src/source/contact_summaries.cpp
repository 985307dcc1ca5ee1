// Contact summaries (WorldSettings::contactSummaries): each step's contacts summed per touching
// pair, and the overlaps of sensors (src/README.md, "Contact summaries").
#include <algorithm>

#include "world_state.h"

namespace chimera::pbd {

void ParticleWorld::Impl::beginSummaries() {
  summaryAcc.clear();
  summaryHead.assign(groups.size(), kNone);
  summaries.clear();
}

// Adds one contact (of the current sub-step, summaryStamp) to its pair's record: a short chain
// per group (a group touches a few things at a time), no hashing, no allocation once warm.
void ParticleWorld::Impl::addToSummary(std::uint32_t group, ContactOther kind, std::uint32_t other,
                                       float impulse, const Vec3& push, float depth,
                                       const Vec3& point, const Vec3& normal, bool sensor) {
  std::uint32_t k = summaryHead[group];
  while (k != kNone && (summaryAcc[k].kind != kind || summaryAcc[k].other != other))
    k = summaryAcc[k].next;
  if (k == kNone) {
    k = static_cast<std::uint32_t>(summaryAcc.size());
    summaryAcc.push_back({group, kind, other, summaryHead[group], 0.0f, -1.0f, Vec3::Zero(), point,
                          normal, 0u, 0u, summaryStamp, sensor});
    summaryHead[group] = k;
  }
  detail::SummaryAcc& s = summaryAcc[k];
  s.impulse += impulse;
  s.push += push;
  if (depth > s.depth) {
    s.depth = depth;
    s.point = point;
    s.normal = normal;
  }
  if (s.subStamp != summaryStamp) {
    s.contacts = std::max(s.contacts, s.subCount);
    s.subCount = 0;
    s.subStamp = summaryStamp;
  }
  ++s.subCount;
}

// After a sub-step's velocity pass: every solved contact with its whole normal impulse, the
// position-level share (pen - old) / (h w) plus the velocity pass's.
void ParticleWorld::Impl::summarizeSubstep() {
  ++summaryStamp;
  const std::uint32_t staticBase = static_cast<std::uint32_t>(pairs.size());
  for (const ActiveContact& ct : active) {
    const float impulse = ct.positionImpulse + ct.normalImpulse;
    // Normal and friction (position-level static friction, the velocity pass's kinetic one).
    const Vec3 push = impulse * ct.n + ct.frictionImpulse + ct.frictionPosition;
    const Vec3 point = x[ct.a] - radius[ct.a] * ct.n;
    const std::uint32_t ga = owner[ct.a];
    if (ct.b != kNone) {
      const std::uint32_t gb = owner[ct.b];
      if (ga < gb)
        addToSummary(ga, ContactOther::Group, gb, impulse, push, ct.depth, point, ct.n, false);
      else
        addToSummary(gb, ContactOther::Group, ga, impulse, -push, ct.depth, point, -ct.n, false);
    } else if (ct.proxy != kNone) {
      addToSummary(ga, ContactOther::Proxy, ct.proxy, impulse, push, ct.depth, point, ct.n, false);
    } else {
      addToSummary(ga, ContactOther::Collider, statics[ct.slot - staticBase].collider, impulse,
                   push, ct.depth, point, ct.n, false);
    }
  }
}

// Sensors are tested once, at the end of the step's positions.
void ParticleWorld::Impl::summarizeSensors() {
  if (sensorPairs.empty() && sensorStatics.empty() && sensorProxyCands.empty()) return;
  ++summaryStamp;
  for (const detail::CandidatePair& p : sensorPairs) {
    const Vec3 d = x[p.a] - x[p.b];
    const float len = d.norm();
    const float pen = radius[p.a] + radius[p.b] - len;
    if (pen <= 0.0f) continue;
    const Vec3 n = len > 1e-12f ? Vec3(d / len) : Vec3::UnitY();
    const Vec3 point = x[p.a] - radius[p.a] * n;
    const std::uint32_t ga = owner[p.a], gb = owner[p.b];
    if (ga < gb)
      addToSummary(ga, ContactOther::Group, gb, 0.0f, Vec3::Zero(), pen, point, n, true);
    else
      addToSummary(gb, ContactOther::Group, ga, 0.0f, Vec3::Zero(), pen, point, -n, true);
  }
  for (const StaticCandidate& s : sensorStatics) {
    const Collider& col = colliders[s.collider].collider;
    const SurfacePoint sp = closestSurface(col, col.pose, x[s.particle], radius[s.particle]);
    const float pen = radius[s.particle] - sp.distance;
    if (pen <= 0.0f) continue;
    addToSummary(owner[s.particle], ContactOther::Collider, s.collider, 0.0f, Vec3::Zero(), pen,
                 x[s.particle] - radius[s.particle] * sp.normal, sp.normal, true);
  }
  for (const ProxyCandidate& c : sensorProxyCands) {
    const ProxyRec& pr = proxies[c.proxy];
    const SurfacePoint sp = closestSurface(
        pr.shapes[c.shape], worldPose(pr.pose, pr.shapes[c.shape].pose), x[c.particle]);
    const float pen = radius[c.particle] - sp.distance;
    if (pen <= 0.0f) continue;
    addToSummary(owner[c.particle], ContactOther::Proxy, c.proxy, 0.0f, Vec3::Zero(), pen,
                 x[c.particle] - radius[c.particle] * sp.normal, sp.normal, true);
  }
}

// Handles, the last sub-step's counts folded in, and the documented order.
void ParticleWorld::Impl::finishSummaries() {
  std::sort(summaryAcc.begin(), summaryAcc.end(),
            [](const detail::SummaryAcc& a, const detail::SummaryAcc& b) {
              if (a.group != b.group) return a.group < b.group;
              if (a.kind != b.kind) return a.kind < b.kind;
              return a.other < b.other;
            });
  for (const detail::SummaryAcc& s : summaryAcc) {
    ContactSummary out;
    out.group = handleOf(s.group);
    out.kind = s.kind;
    if (s.kind == ContactOther::Group) out.otherGroup = handleOf(s.other);
    if (s.kind == ContactOther::Collider) out.collider = colliderSlots.idOf(s.other);
    if (s.kind == ContactOther::Proxy) out.proxy = proxySlots.idOf(s.other);
    out.normalImpulse = s.impulse;
    out.impulse = s.push;
    out.depth = s.depth;
    out.point = s.point;
    out.normal = s.normal;
    out.contacts = std::max(s.contacts, s.subCount);
    out.sensor = s.sensor;
    out.owner = groups[s.group].owner;
    if (s.kind == ContactOther::Group) out.otherOwner = groups[s.other].owner;
    if (s.kind == ContactOther::Proxy) out.otherOwner = proxies[s.other].owner;
    summaries.push_back(out);
  }
  report.contacts = std::span<const ContactSummary>(summaries.data(), summaries.size());
}

}  // namespace chimera::pbd
