// Quarantine of Bullet bodies whose state turned non-finite during a step (stage 7).
#include "world_impl.h"

#include <cmath>

namespace chimera {

using detail::Body;
using detail::fromBt;

// Bullet bodies whose state turned non-finite during the step (DESIGN.md: detected,
// quarantined, reported): the body goes back to its last finite pose (the end of the previous
// step) with zero velocities and leaves the Bullet world, so it cannot poison the bodies it
// touches; it stays Rigid, answers queries, and returns to the world when the user sets its
// velocity (HybridWorld::setVelocity). Its proxy is parked.
void HybridWorld::Impl::quarantineRigid() {
  for (std::uint32_t i = 0; i < bodies.size(); ++i) {
    Body& b = bodies[i];
    if (!b.alive || b.rep != Representation::Rigid || b.quarantined) continue;
    const btTransform& t = b.rigid->getWorldTransform();
    const btQuaternion q = t.getRotation();
    const bool ok = std::isfinite(t.getOrigin().x() + t.getOrigin().y() + t.getOrigin().z() +
                                  q.x() + q.y() + q.z() + q.w()) &&
                    std::isfinite(b.rigid->getLinearVelocity().length2()) &&
                    std::isfinite(b.rigid->getAngularVelocity().length2());
    if (ok) {
      b.lastFinite = {fromBt(t.getOrigin()), detail::fromBt(q)};
      continue;
    }
    world->removeRigidBody(b.rigid.get());
    b.rigid->setCenterOfMassTransform(
        btTransform(detail::bt(b.lastFinite.orientation), detail::bt(b.lastFinite.position)));
    b.rigid->setLinearVelocity(btVector3(0, 0, 0));
    b.rigid->setAngularVelocity(btVector3(0, 0, 0));
    b.rigid->clearForces();
    b.quarantined = true;
    if (b.proxy.isSet() && !b.proxyParked) parkProxy(b);
    quarantined.push_back(idOf(i));
  }
}

}  // namespace chimera
