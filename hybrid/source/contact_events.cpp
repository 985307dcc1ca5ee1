// Contact events (stage 7): Bullet's manifolds and the particle world's contact summaries
// merged per pair of body slots (or body and static slot), compared with the previous step's
// pairs for Begin / Persist / End (hybrid/README.md, "Contact events").
#include "world_impl.h"

namespace chimera {

using detail::fromBt;
using detail::kNone;
using detail::kStaticBit;
using detail::PairContact;

// `a` is a body slot; `other` a body slot or kStaticBit | static slot. The pair is stored with
// the lower body slot first (the normal turned to point into it).
void HybridWorld::Impl::addPairContact(std::uint32_t a, std::uint32_t other, const PairContact& c) {
  PairContact p = c;
  if ((other & kStaticBit) == 0 && other < a) {
    std::swap(a, other);
    p.normal = -p.normal;
    p.push = -p.push;
  }
  p.key = (std::uint64_t(a) << 32) | other;
  contactsNow.push_back(p);
}

void HybridWorld::Impl::forgetContacts(std::uint32_t body, std::uint32_t staticSlot) {
  std::erase_if(contactsPrev, [&](const PairContact& c) {
    const auto a = std::uint32_t(c.key >> 32), o = std::uint32_t(c.key);
    if (body != kNone && (a == body || o == body)) return true;
    return staticSlot != kNone && o == (kStaticBit | staticSlot);
  });
}

void HybridWorld::Impl::gatherContacts() {
  contactEvents.clear();
  contactsNow.clear();
  if (!settings.contactEvents) {
    contactsPrev.clear();
    report.contacts = {};
    return;
  }
  // Bullet: a manifold point touches when it is penetrating or carried an impulse this step.
  const int n = dispatcher->getNumManifolds();
  // The walk is memory-bound (each manifold and body is an allocation of its own): a manifold
  // is read first from its own lines (the point count, the points), prefetched kPrefetchAhead
  // ahead (world_impl.h), and its two bodies only when a point touches; a pile has many
  // manifolds of pairs whose bounds overlap but that hold no touching point.
  constexpr int kAhead = detail::kPrefetchAhead;
  for (int m = 0; m < n; ++m) {
    if (m + kAhead < n) {
      const char* p =
          reinterpret_cast<const char*>(dispatcher->getManifoldByIndexInternal(m + kAhead));
      __builtin_prefetch(p);
      __builtin_prefetch(p + sizeof(btPersistentManifold) - 1);
    }
    const btPersistentManifold* mf = dispatcher->getManifoldByIndexInternal(m);
    if (mf->getNumContacts() == 0) continue;
    PairContact c{0, 0.0f, -1e30f, Vec3::Zero(), Vec3::Zero(), Vec3::UnitY(), 0u, false};
    for (int k = 0; k < mf->getNumContacts(); ++k) {
      const btManifoldPoint& cp = mf->getContactPoint(k);
      if (!(cp.getDistance() <= 0.0f || cp.getAppliedImpulse() > 0.0f)) continue;
      c.impulse += cp.getAppliedImpulse();
      // On body 0: the normal impulse and the two friction impulses of Bullet's solver.
      c.push += cp.getAppliedImpulse() * fromBt(cp.m_normalWorldOnB) +
                cp.m_appliedImpulseLateral1 * fromBt(cp.m_lateralFrictionDir1) +
                cp.m_appliedImpulseLateral2 * fromBt(cp.m_lateralFrictionDir2);
      ++c.contacts;
      if (-cp.getDistance() > c.depth) {
        c.depth = -cp.getDistance();
        c.point = fromBt(cp.getPositionWorldOnB());
        c.normal = fromBt(cp.m_normalWorldOnB);  // from body 1 toward body 0
      }
    }
    if (c.contacts == 0) continue;
    const btCollisionObject* o0 = mf->getBody0();
    const btCollisionObject* o1 = mf->getBody1();
    const int i0 = o0->getUserIndex(), i1 = o1->getUserIndex();
    if (i0 < 0 && i1 < 0) continue;
    c.depth = std::max(c.depth, 0.0f);
    c.sensor = !o0->hasContactResponse() || !o1->hasContactResponse();
    // Each side as a body slot or a static slot (user index 2).
    auto side = [](const btCollisionObject* o) {
      return o->getUserIndex() >= 0 ? std::uint32_t(o->getUserIndex())
                                    : kStaticBit | std::uint32_t(o->getUserIndex2());
    };
    if (i0 >= 0) {
      addPairContact(std::uint32_t(i0), side(o1), c);
    } else {
      c.normal = -c.normal;  // into body 1
      c.push = -c.push;
      addPairContact(std::uint32_t(i1), side(o0), c);
    }
  }
  // The particle world: pairs with a particle body (ropes have no owner and are skipped).
  if (particleReport != nullptr) {
    for (const pbd::ContactSummary& s : particleReport->contacts) {
      if (s.owner == kNone || s.owner >= bodies.size() || !bodies[s.owner].alive) continue;
      std::uint32_t other = kNone;
      if (s.kind == pbd::ContactOther::Collider) {
        if (s.collider.index < colliderStatic.size()) other = colliderStatic[s.collider.index];
        if (other != kNone) other |= kStaticBit;
      } else if (s.otherOwner < bodies.size() && bodies[s.otherOwner].alive) {
        other = s.otherOwner;
      }
      if (other == kNone) continue;
      addPairContact(
          s.owner, other,
          {0, s.normalImpulse, s.depth, s.impulse, s.point, s.normal, s.contacts, s.sensor});
    }
  }
  // One record per pair (a compound's child manifolds, both sources), sorted by key.
  std::sort(contactsNow.begin(), contactsNow.end(),
            [](const PairContact& x, const PairContact& y) { return x.key < y.key; });
  std::size_t kept = 0;
  for (std::size_t k = 0; k < contactsNow.size(); ++k) {
    const PairContact& c = contactsNow[k];
    if (kept > 0 && contactsNow[kept - 1].key == c.key) {
      PairContact& into = contactsNow[kept - 1];
      into.impulse += c.impulse;
      into.push += c.push;
      into.contacts += c.contacts;
      into.sensor = into.sensor || c.sensor;
      if (c.depth > into.depth) {
        into.depth = c.depth;
        into.point = c.point;
        into.normal = c.normal;
      }
    } else {
      contactsNow[kept++] = c;
    }
  }
  contactsNow.resize(kept);
  // Begin / Persist / End by a merge of the two sorted lists.
  auto event = [&](const PairContact& c, ContactPhase phase) {
    ContactEvent e;
    e.phase = phase;
    const auto a = std::uint32_t(c.key >> 32), o = std::uint32_t(c.key);
    e.a = idOf(a);
    e.repA = bodies[a].rep;
    if (o & kStaticBit) {
      e.staticId = staticSlots.idOf(o & ~kStaticBit);
    } else {
      e.b = idOf(o);
      e.repB = bodies[o].rep;
    }
    e.normalImpulse = phase == ContactPhase::End ? 0.0f : c.impulse;
    e.impulse = phase == ContactPhase::End ? Vec3::Zero() : c.push;
    e.depth = c.depth;
    e.point = c.point;
    e.normal = c.normal;
    e.contacts = phase == ContactPhase::End ? 0u : c.contacts;
    e.sensor = c.sensor;
    contactEvents.push_back(e);
  };
  std::size_t p = 0, q = 0;
  while (p < contactsPrev.size() || q < contactsNow.size()) {
    if (q == contactsNow.size() ||
        (p < contactsPrev.size() && contactsPrev[p].key < contactsNow[q].key)) {
      event(contactsPrev[p++], ContactPhase::End);
    } else if (p < contactsPrev.size() && contactsPrev[p].key == contactsNow[q].key) {
      event(contactsNow[q++], ContactPhase::Persist);
      ++p;
    } else {
      event(contactsNow[q++], ContactPhase::Begin);
    }
  }
  std::swap(contactsPrev, contactsNow);  // both keep their capacity
  report.contacts = contactEvents;
}

}  // namespace chimera
