// The energy ledger: the world's total energy sampled at stage boundaries, per body.
#include "world_impl.h"

namespace chimera {

using detail::Body;

double HybridWorld::Impl::groupEnergy(pbd::GroupHandle g) const {
  const auto x = particles.positions(g);
  const auto v = particles.velocities(g);
  const auto m = particles.masses(g);
  const auto w = particles.inverseMasses(g);
  double e = particles.elasticEnergy(g);
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!(w[i] > 0.0f)) continue;  // pinned particles carry no energy of their own
    e += 0.5 * double(m[i]) * double(v[i].squaredNorm()) -
         double(m[i]) * double(settings.gravity.dot(x[i]));
  }
  return e;
}

double HybridWorld::Impl::bodyEnergy(std::uint32_t k) const {
  const Body& b = bodies[k];
  if (!b.alive) return 0.0;
  if (b.rep == Representation::Particles) return groupEnergy(b.particle.group);
  const btRigidBody* rb = b.rigid.body.get();
  if (rb->getInvMass() <= 0.0f) return 0.0;
  const double m = 1.0 / double(rb->getInvMass());
  const btVector3 v = rb->getLinearVelocity(), w = rb->getAngularVelocity();
  const btVector3 l = rb->getInvInertiaTensorWorld().inverse() * w;
  const btVector3 c = rb->getCenterOfMassPosition();
  return 0.5 * m * double(v.length2()) + 0.5 * double(w.dot(l)) -
         m * double(settings.gravity.dot(Vec3(c.x(), c.y(), c.z())));
}

double HybridWorld::Impl::ropeEnergy(std::uint32_t r) const {
  return ropes[r].group.isSet() && particles.contains(ropes[r].group) ? groupEnergy(ropes[r].group)
                                                                      : 0.0;
}

double HybridWorld::Impl::ledgerSample(const char* stage) {
  const std::size_t nb = bodies.size(), n = nb + ropes.size();
  if (ledgerBody.size() < n) ledgerBody.resize(n, 0.0);  // grows with the world only
  double total = 0.0;
  EnergyLedger& l = report.energy;
  for (std::size_t k = 0; k < n; ++k) {
    if (k + detail::kPrefetchAhead < nb) {
      const Body& ahead = bodies[k + detail::kPrefetchAhead];
      if (ahead.alive && ahead.rep == Representation::Rigid)
        detail::prefetchRigidBody(ahead.rigid.body.get());
    }
    const double e = k < nb ? bodyEnergy(std::uint32_t(k)) : ropeEnergy(std::uint32_t(k - nb));
    if (stage != nullptr && k < nb && bodies[k].alive && e - ledgerBody[k] > l.largestRise) {
      l.largestRise = e - ledgerBody[k];
      l.largestRiseBody = idOf(std::uint32_t(k));
      l.largestRiseStage = stage;
    }
    ledgerBody[k] = e;
    total += e;
  }
  for (const pbd::GroupHandle g : debrisGroups) total += groupEnergy(g);  // no body: no rise
  ledgerLayout = nb;
  return total;
}

double HybridWorld::Impl::ledgerCommands(double before) {
  // A step of switches only changed the switched bodies: the others' energies are the bits of
  // the sample before stage 1 (a rise of exactly 0, never the largest), so re-evaluating the
  // switched ones, in ascending slot order as the full sample would, gives the same entries and
  // the same largest rise. Fractures and debris removal add and drop bodies and groups: those
  // steps take the full sample.
  if (!fractureEvents.empty() || report.debris.removedPieces > 0 || ledgerLayout != bodies.size())
    return ledgerSample("commands");
  ledgerChanged.clear();
  for (const SwitchEvent& s : switchEvents) ledgerChanged.push_back(s.body.index);
  std::sort(ledgerChanged.begin(), ledgerChanged.end());
  ledgerChanged.erase(std::unique(ledgerChanged.begin(), ledgerChanged.end()), ledgerChanged.end());
  EnergyLedger& l = report.energy;
  double delta = 0.0;
  for (std::uint32_t k : ledgerChanged) {
    const double e = bodyEnergy(k);
    if (bodies[k].alive && e - ledgerBody[k] > l.largestRise) {
      l.largestRise = e - ledgerBody[k];
      l.largestRiseBody = idOf(k);
      l.largestRiseStage = "commands";
    }
    delta += e - ledgerBody[k];
    ledgerBody[k] = e;
  }
  return before + delta;
}

}  // namespace chimera
