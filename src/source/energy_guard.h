// The velocity pass's energy guard, the template part (the solve it re-runs is a lambda).
#pragma once

#include <cmath>

#include "world_state.h"

namespace chimera::pbd {

template <class Solve>
void ParticleWorld::Impl::guardIslandEnergy(Solve& solve) {
  // Every per-node value lives at the node's slot k (its place in islandNodes); an island's at
  // its root's slot (islandsOfContacts).
  const std::uint32_t slots = static_cast<std::uint32_t>(islandNodes.size());
  auto rootSlot = [this](std::uint32_t k) { return nodeSlot[islandRoot(islandNodes[k])]; };
  islandElastic.assign(slots, 0.0);
  for (std::uint32_t k = 0; k < slots; ++k)
    islandElastic[rootSlot(k)] += nodeEnergy(islandNodes[k]);
  bool any = false;
  for (std::uint32_t k = 0; k < slots; ++k) {
    const std::uint32_t root = rootSlot(k);
    if (root != k || (islandFlag[root] & 2)) continue;
    // Tolerance: the rounding of float velocities in double sums, ~1e-6 relative.
    if (islandElastic[root] > islandRef[root] * (1.0 + 1e-6) + 1e-12) {
      islandFlag[root] |= 1;
      any = true;
    }
  }
  if (!any) return;
  // Keep the elastic solution, restore the entry state, solve inelastically.
  nodeVe.resize(slots);
  nodeWe.resize(slots);
  proxyImpulseElastic.resize(proxies.size());
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  const std::uint32_t nb = n + static_cast<std::uint32_t>(shapes.size());
  std::vector<std::uint8_t>& redo = islandFlag;
  for (std::uint32_t k = 0; k < slots; ++k) {
    if (!(redo[rootSlot(k)] & 1)) continue;
    const std::uint32_t node = islandNodes[k];
    if (node < n) {
      nodeVe[k] = v[node];
    } else if (node < nb) {
      nodeVe[k] = bodies[node - n].v;
      nodeWe[k] = bodies[node - n].omega;
    } else {
      nodeVe[k] = proxies[node - nb].v;
      nodeWe[k] = proxies[node - nb].omega;
      proxyImpulseElastic[node - nb] = proxies[node - nb].impulse;
      proxies[node - nb].impulse = proxyImpulseEntry[node - nb];
    }
    restoreNode(node, nodeV[k], nodeW[k]);
  }
  contactNormalElastic.resize(active.size());
  contactFrictionElastic.resize(active.size());
  for (std::size_t q = 0; q < active.size(); ++q) {
    if (!(redo[contactIsland[q]] & 1)) continue;
    contactNormalElastic[q] = active[q].normalImpulse;
    contactFrictionElastic[q] = active[q].frictionImpulse;
    active[q].normalImpulse = 0.0f;
    active[q].frictionImpulse = Vec3::Zero();
  }
  // Only flagged islands (bit 0): the solve's filter reads the flag as a boolean, so clear the
  // other bits of islands that are not re-solved.
  for (std::uint32_t k = 0; k < slots; ++k) {
    const std::uint32_t root = rootSlot(k);
    if (!(islandFlag[root] & 1)) islandFlag[root] = 0;
  }
  solve(&islandFlag, false);
  // E(s) = E0 + s B + s^2 A over the island, with dv = v_e - v_0 per node.
  islandA.assign(slots, 0.0);
  islandB.assign(slots, 0.0);
  islandRef.resize(slots);
  std::vector<double>& e0 = islandElastic;  // reused: inelastic energies
  for (std::uint32_t k = 0; k < slots; ++k) {
    const std::uint32_t root = rootSlot(k);
    if (islandFlag[root] & 1) e0[root] = 0.0;
  }
  for (std::uint32_t k = 0; k < slots; ++k) {
    const std::uint32_t root = rootSlot(k);
    if (!(islandFlag[root] & 1)) continue;
    const std::uint32_t node = islandNodes[k];
    e0[root] += nodeEnergy(node);
    double a = 0.0, b = 0.0;
    if (node < n) {
      const Vec3 dv = nodeVe[k] - v[node];
      a = 0.5 * double(mass[node]) * dv.squaredNorm();
      b = double(mass[node]) * double(v[node].dot(dv));
    } else if (node < nb) {
      const RigidBodyState& body = bodies[node - n];
      const Vec3 dv = nodeVe[k] - body.v, dw = nodeWe[k] - body.omega;
      a = 0.5 * double(body.mass) * dv.squaredNorm() + 0.5 * double(dw.dot(body.inertia * dw));
      b = double(body.mass) * double(body.v.dot(dv)) + double(body.omega.dot(body.inertia * dw));
    } else {
      const ProxyRec& pr = proxies[node - nb];
      if (pr.invMass > 0.0f) {
        const Vec3 dv = nodeVe[k] - pr.v;
        const Vec3 lw = pr.pose.orientation.conjugate() * pr.omega;
        const Vec3 ldw = pr.pose.orientation.conjugate() * (nodeWe[k] - pr.omega);
        a = 0.5 * double(dv.squaredNorm()) / pr.invMass;
        b = double(pr.v.dot(dv)) / pr.invMass;
        for (int c = 0; c < 3; ++c) {
          if (pr.invInertiaLocal[c] <= 0.0f) continue;
          a += 0.5 * double(ldw[c] * ldw[c]) / pr.invInertiaLocal[c];
          b += double(lw[c] * ldw[c]) / pr.invInertiaLocal[c];
        }
      }
    }
    islandA[root] += a;
    islandB[root] += b;
  }
  // The blend factor per island, kept in islandA (no longer needed after this).
  for (std::uint32_t k = 0; k < slots; ++k) {
    const std::uint32_t root = rootSlot(k);
    if (root != k || !(islandFlag[root] & 1)) continue;
    const double a = islandA[root], b = islandB[root], slack = islandRef[root] - e0[root];
    double sBlend = 0.0;
    if (slack > 0.0) {
      if (a <= 0.0)
        sBlend = b > 0.0 ? std::min(1.0, slack / b) : 1.0;
      else
        sBlend = std::clamp((-b + std::sqrt(b * b + 4.0 * a * slack)) / (2.0 * a), 0.0, 1.0);
    }
    islandA[root] = sBlend;
  }
  for (std::uint32_t k = 0; k < slots; ++k) {
    const std::uint32_t root = rootSlot(k);
    if (!(islandFlag[root] & 1)) continue;
    const std::uint32_t node = islandNodes[k];
    const float sb = static_cast<float>(islandA[root]);
    if (node < n) {
      v[node] += sb * (nodeVe[k] - v[node]);
    } else if (node < nb) {
      RigidBodyState& body = bodies[node - n];
      body.v += sb * (nodeVe[k] - body.v);
      body.omega += sb * (nodeWe[k] - body.omega);
    } else {
      ProxyRec& pr = proxies[node - nb];
      pr.v += sb * (nodeVe[k] - pr.v);
      pr.omega += sb * (nodeWe[k] - pr.omega);
      ProxyImpulse& im = pr.impulse;
      const ProxyImpulse& ie = proxyImpulseElastic[node - nb];
      im.linear += sb * (ie.linear - im.linear);
      im.angular += sb * (ie.angular - im.angular);
      im.angularAboutOrigin += sb * (ie.angularAboutOrigin - im.angularAboutOrigin);
    }
  }
  for (std::size_t q = 0; q < active.size(); ++q) {
    if (!(islandFlag[contactIsland[q]] & 1)) continue;
    const float sb = static_cast<float>(islandA[contactIsland[q]]);
    ActiveContact& ct = active[q];
    ct.normalImpulse += sb * (contactNormalElastic[q] - ct.normalImpulse);
    ct.frictionImpulse += sb * (contactFrictionElastic[q] - ct.frictionImpulse);
  }
  ++guardedIslands;
}

}  // namespace chimera::pbd
