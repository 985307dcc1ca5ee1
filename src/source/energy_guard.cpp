// The velocity pass's energy guard: contact islands, their entry state and energies.
#include <algorithm>
#include <numeric>

#include "world_state.h"

namespace chimera::pbd {

// Contacts never add kinetic energy, whatever e <= 1, friction and the number of contacts.
// Newton's law v_n' = -e v_n applied contact by contact can raise the energy of a body with
// several coupled contacts (a known property of the Newton law; Stronge's energetic law does
// not do it). The guard makes it impossible: per contact island (free particles, rigid
// clusters and proxies linked by this sub-step's contacts), the kinetic energy after the pass
// may not exceed the energy the island would have with no contact this sub-step (its entry
// velocities less what its contact corrections gave it). An island that would is solved again
// fully inelastically (projected Gauss-Seidel with targets 0 only ever removes energy), and the
// two solutions are blended, v = v_0 + s (v_e - v_0), with the largest s in [0, 1] that keeps
// the bound. Blending two feasible impulse sets gives a feasible one (non-negative normal
// impulses, friction inside its cone), so the result is still a contact solution. Islands
// touched by a kinematic proxy are driven from outside and not guarded.
void ParticleWorld::Impl::islandsOfContacts() {
  const std::uint32_t nodes = nodeCount();
  // Per node: exactly the nodes (resize would double); per contact and per slot: room for a
  // quarter more than the most seen (makeRoom, src/README.md "Memory").
  makeRoomExactly(islandParent, nodes);
  islandParent.resize(nodes);
  std::iota(islandParent.begin(), islandParent.end(), 0u);
  nodeSlot.assign(nodes, kNone);
  makeRoom(contactIsland, active.size());
  contactIsland.resize(active.size());
  for (const ActiveContact& ct : active) {
    const std::uint32_t a = islandRoot(nodeOfParticle(ct.a));
    std::uint32_t b = kNone;
    if (ct.b != kNone && w[ct.b] > 0.0f) b = islandRoot(nodeOfParticle(ct.b));
    if (ct.proxy != kNone) b = islandRoot(nodeOfProxy(ct.proxy));
    if (b != kNone && a != b) islandParent[std::max(a, b)] = std::min(a, b);
  }
  // The nodes the contacts touch, in contact order, each at a slot: the per-node and per-island
  // arrays below are indexed by slot (an island by its root's), sized by the nodes in contact
  // instead of every node of the world (a rigid cluster is one node, whatever its particles).
  islandNodes.clear();
  auto touch = [&](std::uint32_t node) {
    if (nodeSlot[node] != kNone) return;
    nodeSlot[node] = static_cast<std::uint32_t>(islandNodes.size());
    islandNodes.push_back(node);
  };
  for (const ActiveContact& ct : active) {
    touch(nodeOfParticle(ct.a));
    if (ct.b != kNone && w[ct.b] > 0.0f) touch(nodeOfParticle(ct.b));
    if (ct.proxy != kNone) touch(nodeOfProxy(ct.proxy));
  }
  // Every scratch array at its full size here, so that the rare steps in which the guard acts
  // allocate nothing either.
  const std::size_t slots = islandNodes.size();
  makeRoom(islandFlag, slots);
  islandFlag.assign(slots, 0);
  for (auto* arr : {&nodeV, &nodeW, &nodeVe, &nodeWe}) {
    makeRoom(*arr, slots);
    arr->resize(slots);
  }
  for (auto* arr : {&islandRef, &islandElastic, &islandA, &islandB}) {
    makeRoom(*arr, slots);
    arr->resize(slots);
  }
  for (auto* arr : {&proxyImpulseEntry, &proxyImpulseElastic}) {
    makeRoomExactly(*arr, proxies.size());
    arr->resize(proxies.size());
  }
  makeRoom(contactNormalElastic, active.size());
  contactNormalElastic.resize(active.size());
  makeRoom(contactFrictionElastic, active.size());
  contactFrictionElastic.resize(active.size());
  // Every island's root is a node some contact touches (the lowest node of the island).
  for (std::size_t q = 0; q < active.size(); ++q) {
    const ActiveContact& ct = active[q];
    contactIsland[q] = nodeSlot[islandRoot(nodeOfParticle(ct.a))];
    if (ct.proxy != kNone && proxies[ct.proxy].invMass <= 0.0f)
      islandFlag[contactIsland[q]] |= 2;  // driven
  }
}

double ParticleWorld::Impl::nodeEnergy(std::uint32_t node) const {
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  const std::uint32_t nb = n + static_cast<std::uint32_t>(shapes.size());
  if (node < n) return w[node] > 0.0f ? 0.5 * double(mass[node]) * v[node].squaredNorm() : 0.0;
  if (node < nb) {
    const RigidBodyState& b = bodies[node - n];
    return 0.5 * double(b.mass) * b.v.squaredNorm() +
           0.5 * double(b.omega.dot(b.inertia * b.omega));
  }
  const ProxyRec& pr = proxies[node - nb];
  if (pr.invMass <= 0.0f) return 0.0;
  const Vec3 local = pr.pose.orientation.conjugate() * pr.omega;
  double e = 0.5 * double(pr.v.squaredNorm()) / pr.invMass;
  for (int k = 0; k < 3; ++k)
    if (pr.invInertiaLocal[k] > 0.0f)
      e += 0.5 * double(local[k] * local[k]) / pr.invInertiaLocal[k];
  return e;
}

void ParticleWorld::Impl::restoreNode(std::uint32_t node, const Vec3& lin, const Vec3& ang) {
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  const std::uint32_t nb = n + static_cast<std::uint32_t>(shapes.size());
  if (node < n) {
    v[node] = lin;
  } else if (node < nb) {
    bodies[node - n].v = lin;
    bodies[node - n].omega = ang;
  } else {
    proxies[node - nb].v = lin;
    proxies[node - nb].omega = ang;
  }
}

// Entry state of every node in a contact island, and each island's reference energy: the
// kinetic energy with this sub-step's contact corrections taken out.
void ParticleWorld::Impl::snapshotIslands(float h) {
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  const std::uint32_t nb = n + static_cast<std::uint32_t>(shapes.size());
  const std::uint32_t slots = static_cast<std::uint32_t>(islandNodes.size());
  nodeV.resize(slots);
  nodeW.resize(slots);
  islandRef.assign(slots, 0.0);
  proxyImpulseEntry.resize(proxies.size());
  const float invH = 1.0f / h;
  for (std::uint32_t slot = 0; slot < slots; ++slot) {
    const std::uint32_t node = islandNodes[slot];
    const std::uint32_t root = nodeSlot[islandRoot(node)];
    double ref = 0.0;
    if (node < n) {
      nodeV[slot] = v[node];
      ref = 0.5 * double(mass[node]) * (v[node] - invH * contactCorr[node]).squaredNorm();
    } else if (node < nb) {
      const std::uint32_t k = node - n;
      const RigidBodyState& b = bodies[k];
      nodeV[slot] = b.v;
      nodeW[slot] = b.omega;
      Vec3 p = b.momentum, l = b.angularMomentum;
      const ShapeC& sc = shapes[k];
      for (std::uint32_t j = sc.members.first; j < sc.members.end(); ++j) {
        const std::uint32_t i = shapeIdx[j];
        if (rigidOf[i] != k) continue;
        const Vec3 ji = (mass[i] * invH) * contactCorr[i];
        p -= ji;
        l -= (x[i] - b.c).cross(ji);
      }
      ref = 0.5 * double(p.squaredNorm()) * b.invMass + 0.5 * double(l.dot(b.invInertia * l));
    } else {
      const std::uint32_t q = node - nb;
      const ProxyRec& pr = proxies[q];
      nodeV[slot] = pr.v;
      nodeW[slot] = pr.omega;
      proxyImpulseEntry[q] = pr.impulse;
      if (pr.invMass > 0.0f) {
        const Vec3 local = pr.posePrev.orientation.conjugate() * pr.omegaStart;
        ref = 0.5 * double(pr.vStart.squaredNorm()) / pr.invMass;
        for (int k = 0; k < 3; ++k)
          if (pr.invInertiaLocal[k] > 0.0f)
            ref += 0.5 * double(local[k] * local[k]) / pr.invInertiaLocal[k];
      }
    }
    islandRef[root] += ref;
  }
}

}  // namespace chimera::pbd
