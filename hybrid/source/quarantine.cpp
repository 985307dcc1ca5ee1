// Quarantine of Bullet bodies whose state turned non-finite during a step (stage 7).
#include "world_impl.h"

#include <cmath>

namespace chimera {

using detail::Body;
using detail::fromBt;

// Bullet bodies whose state turned non-finite during the step (hybrid/README.md, Quarantine):
// the body goes back to its last finite pose (the end of the previous step) with zero
// velocities and leaves the Bullet world, so it cannot poison the bodies it touches; it stays
// Rigid, answers queries, and returns to the world when the user sets its velocity
// (HybridWorld::setVelocity). Its proxy is parked.
void HybridWorld::Impl::quarantineRigid() {
  for (std::uint32_t i = 0; i < bodies.size(); ++i) {
    if (i + detail::kPrefetchAhead < bodies.size()) {
      const Body& ahead = bodies[i + detail::kPrefetchAhead];
      if (ahead.alive && ahead.rep == Representation::Rigid)
        detail::prefetchRigidBody(ahead.rigid.body.get());
    }
    Body& b = bodies[i];
    if (!b.alive || b.rep != Representation::Rigid || b.rigid.quarantined) continue;
    const btTransform& t = b.rigid.body->getWorldTransform();
    const btQuaternion q = t.getRotation();
    const bool ok = std::isfinite(t.getOrigin().x() + t.getOrigin().y() + t.getOrigin().z() +
                                  q.x() + q.y() + q.z() + q.w()) &&
                    std::isfinite(b.rigid.body->getLinearVelocity().length2()) &&
                    std::isfinite(b.rigid.body->getAngularVelocity().length2());
    if (ok) {
      b.rigid.lastFinite = {fromBt(t.getOrigin()), detail::fromBt(q)};
      continue;
    }
    world->removeRigidBody(b.rigid.body.get());
    b.rigid.body->setCenterOfMassTransform(btTransform(detail::bt(b.rigid.lastFinite.orientation),
                                                       detail::bt(b.rigid.lastFinite.position)));
    b.rigid.body->setLinearVelocity(btVector3(0, 0, 0));
    b.rigid.body->setAngularVelocity(btVector3(0, 0, 0));
    b.rigid.body->clearForces();
    b.rigid.quarantined = true;
    if (b.proxy.handle.isSet() && !b.proxy.parked) parkProxy(b);
    quarantined.push_back(idOf(i));
  }
}

}  // namespace chimera
