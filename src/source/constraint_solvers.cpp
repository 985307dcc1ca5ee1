// Constraint solvers: volumes, attachments, attachments to rigid proxies, general constraints.
#include "world_state.h"

namespace chimera::pbd {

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

}  // namespace chimera::pbd
