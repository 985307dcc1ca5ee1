// Constraint projections against their definitions: the mass-weighted minimal displacement, XPBD,
// the volume constraint and the robust rotation extraction.
#include <chimera/pbd/projections.h>
#include <gtest/gtest.h>

#include <random>

namespace chimera::pbd {
namespace {

// The in-place form of the XPBD distance projection, for the tests.
float distanceStep(Vec3& a, float wa, Vec3& b, float wb, float rest, DistanceKind kind,
                   float alphaTilde, float& lambda) {
  Vec3 da, db;
  const float c = solveDistance(a, wa, b, wb, rest, kind, alphaTilde, lambda, da, db);
  a += da;
  b += db;
  return c;
}

float uniform(std::mt19937& rng, float lo, float hi) {
  // Our own mapping from raw bits: std::uniform_real_distribution is not specified bit-exactly.
  return lo + (hi - lo) * static_cast<float>(rng() >> 8) / static_cast<float>(1u << 24);
}
Vec3 randomVec(std::mt19937& rng, float s) {
  return {uniform(rng, -s, s), uniform(rng, -s, s), uniform(rng, -s, s)};
}

// The closed form against the argmin of m_a |d_a|^2 + m_b |d_b|^2 subject to |xa' - xb'| = L.
// The cost splits into M |c' - c|^2 + mu |r' - r|^2 (c the mass-weighted centre, r = xa - xb,
// mu = m_a m_b / M), so a brute-force search over feasible r' = L u (u on a dense set of unit
// vectors) and perturbed centres must never beat it.
TEST(DistanceKernel, ClosedFormIsTheMassWeightedArgmin) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const float ma = uniform(rng, 0.1f, 10.0f), mb = uniform(rng, 0.1f, 10.0f);
    const Vec3 a0 = randomVec(rng, 1.0f), b0 = randomVec(rng, 1.0f);
    const float len = uniform(rng, 0.1f, 2.0f);
    Vec3 a = a0, b = b0;
    projectDistanceExact(a, 1.0f / ma, b, 1.0f / mb, len);
    EXPECT_NEAR((a - b).norm(), len, 1e-5f);  // float rounding of unit-size vectors
    auto cost = [&](const Vec3& xa, const Vec3& xb) {
      return ma * (xa - a0).squaredNorm() + mb * (xb - b0).squaredNorm();
    };
    const double best = cost(a, b);
    const float m = ma + mb;
    const Vec3 c = (ma * a0 + mb * b0) / m;
    for (int s = 0; s < 4000; ++s) {
      const Vec3 u = randomVec(rng, 1.0f).normalized();
      const Vec3 cc = c + (s % 2 ? randomVec(rng, 0.01f) : Vec3::Zero());
      const Vec3 xa = cc + (mb / m) * len * u, xb = cc - (ma / m) * len * u;
      // Relative slack 1e-5: rounding of the costs themselves.
      EXPECT_GE(cost(xa, xb), best * (1.0 - 1e-5) - 1e-7) << "trial " << trial;
    }
    // Mass-weighted centre does not move (no net momentum from an internal constraint).
    EXPECT_LT(((ma * a + mb * b) / m - c).norm(), 1e-6f);
  }
}

// The projection is central: equal and opposite mass-weighted moves along the pair's axis, so
// neither linear nor angular momentum (about any point) changes. 1e-6 relative: rounding.
TEST(DistanceKernel, CorrectionCarriesNoNetLinearOrAngularImpulse) {
  std::mt19937 rng(21);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec3 a = randomVec(rng, 2), b = randomVec(rng, 2);
    const float ma = uniform(rng, 0.1f, 10), mb = uniform(rng, 0.1f, 10);
    float lambda = 0.0f;
    Vec3 da, db;
    solveDistance(a, 1 / ma, b, 1 / mb, 0.5f, DistanceKind::Equal, 1e-3f, lambda, da, db);
    const float scale = ma * da.norm() + mb * db.norm();
    EXPECT_LT((ma * da + mb * db).norm(), 1e-6f * scale);
    const float scaleL = ma * a.norm() * da.norm() + mb * b.norm() * db.norm();
    EXPECT_LT((ma * a.cross(da) + mb * b.cross(db)).norm(), 1e-6f * scaleL);
  }
}

TEST(DistanceKernel, StretchedPairComesCloserCompressedPairSeparates) {
  Vec3 a(0, 0, 0), b(2, 0, 0);
  projectDistanceExact(a, 1.0f, b, 1.0f, 1.0f);
  EXPECT_FLOAT_EQ(a.x(), 0.5f);
  EXPECT_FLOAT_EQ(b.x(), 1.5f);
  Vec3 c(0, 0, 0), d(0.5f, 0, 0);
  projectDistanceExact(c, 1.0f, d, 3.0f, 1.0f);  // d is 3x lighter: moves 3x as far
  EXPECT_FLOAT_EQ(c.x(), -0.125f);
  EXPECT_FLOAT_EQ(d.x(), 0.875f);
}

TEST(DistanceKernel, HardXpbdEqualsExactClosedForm) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    Vec3 a = randomVec(rng, 1), b = randomVec(rng, 1), a2 = a, b2 = b;
    const float wa = uniform(rng, 0.1f, 5), wb = uniform(rng, 0.1f, 5);
    float lambda = 0.0f;
    distanceStep(a, wa, b, wb, 0.7f, DistanceKind::Equal, 0.0f, lambda);
    projectDistanceExact(a2, wa, b2, wb, 0.7f);
    EXPECT_LT((a - a2).norm(), 1e-6f);
    EXPECT_LT((b - b2).norm(), 1e-6f);
  }
}

TEST(DistanceKernel, InequalitiesProjectOnlyWhenViolated) {
  Vec3 a(0, 0, 0), b(0.5f, 0, 0);
  float lambda = 0.0f;
  distanceStep(a, 1, b, 1, 1.0f, DistanceKind::AtMost, 0.0f, lambda);  // rope, slack
  EXPECT_EQ(b.x(), 0.5f);
  distanceStep(a, 1, b, 1, 1.0f, DistanceKind::AtLeast, 0.0f, lambda);  // strut, too short
  EXPECT_NEAR((a - b).norm(), 1.0f, 1e-6f);
  Vec3 c(0, 0, 0), d(3, 0, 0);
  distanceStep(c, 1, d, 1, 1.0f, DistanceKind::AtLeast, 0.0f, lambda);  // strut, long: free
  EXPECT_EQ(d.x(), 3.0f);
  distanceStep(c, 1, d, 1, 1.0f, DistanceKind::AtMost, 0.0f, lambda);  // rope, taut
  EXPECT_NEAR((c - d).norm(), 1.0f, 1e-6f);
}

TEST(DistanceKernel, CoincidentParticlesNeverMakeNaN) {
  Vec3 a(1, 2, 3), b(1, 2, 3);
  projectDistanceExact(a, 1, b, 1, 0.5f);
  float lambda = 0.0f;
  distanceStep(a, 1, b, 1, 0.5f, DistanceKind::Equal, 0.0f, lambda);
  EXPECT_TRUE(a.allFinite() && b.allFinite() && std::isfinite(lambda));
  EXPECT_EQ(a, Vec3(1, 2, 3));  // the documented fallback: left where they are
}

TEST(DistanceKernel, ComplianceSoftensInProportion) {
  // One XPBD iteration from lambda = 0: correction = C * w / (w + alpha~). With w_a + w_b = 2
  // and alpha~ = 2 the pair closes half of its stretch.
  Vec3 a(0, 0, 0), b(2, 0, 0);
  float lambda = 0.0f;
  distanceStep(a, 1, b, 1, 1.0f, DistanceKind::Equal, 2.0f, lambda);
  EXPECT_NEAR((a - b).norm(), 1.5f, 1e-6f);
  EXPECT_NEAR(lambda, -0.25f, 1e-6f);  // dlambda = -C / (sum w + alpha~) = -1/4
}

TEST(GeneralKernel, DistanceWrittenAsGeneralConstraintMatchesTheClosedForm) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    Vec3 a = randomVec(rng, 1), b = randomVec(rng, 1), a2 = a, b2 = b;
    const float w[2] = {uniform(rng, 0.1f, 5), uniform(rng, 0.1f, 5)};
    const Vec3 n = (a - b).normalized();
    const Vec3 grad[2] = {n, -n};
    float lambda = 0.0f;
    const float dl = solveGeneral(w, (a - b).norm() - 0.7f, grad, false, 0.0f, lambda);
    a += w[0] * dl * grad[0];
    b += w[1] * dl * grad[1];
    projectDistanceExact(a2, w[0], b2, w[1], 0.7f);
    EXPECT_LT((a - a2).norm(), 1e-5f);
    EXPECT_LT((b - b2).norm(), 1e-5f);
  }
}

TEST(GeneralKernel, InequalityActsOnlyWhenNegativeAndVanishingGradientIsSafe) {
  const float w[1] = {1.0f};
  const Vec3 up[1] = {Vec3::UnitY()};
  float lambda = 0.0f;
  EXPECT_FLOAT_EQ(solveGeneral(w, -0.5f, up, true, 0.0f, lambda), 0.5f);  // C = y >= 0
  EXPECT_EQ(solveGeneral(w, 0.3f, up, true, 0.0f, lambda), 0.0f);
  const Vec3 zero[1] = {Vec3::Zero()};
  EXPECT_EQ(solveGeneral(w, -1.0f, zero, false, 0.0f, lambda), 0.0f);
}

TEST(VolumeKernel, RestoresVolumeAndKeepsMomentum) {
  Vec3 p[4] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const float rest = tetraVolume(p[0], p[1], p[2], p[3]);
  p[3] = Vec3(0.1f, 0.2f, 0.5f);  // squashed
  const float m[4] = {1, 2, 3, 4};
  const float w[4] = {1, 0.5f, 1.0f / 3, 0.25f};
  Vec3 before = Vec3::Zero();
  for (int i = 0; i < 4; ++i) before += m[i] * p[i];
  for (int it = 0; it < 20; ++it) {
    float lambda = 0.0f;
    Vec3 corr[4];
    solveVolume(p, w, rest, 0.0f, lambda, corr);
    for (int i = 0; i < 4; ++i) p[i] += corr[i];
  }
  EXPECT_NEAR(tetraVolume(p[0], p[1], p[2], p[3]), rest, 1e-6f);
  Vec3 after = Vec3::Zero();
  for (int i = 0; i < 4; ++i) after += m[i] * p[i];
  EXPECT_LT((after - before).norm(), 1e-5f);  // sum m_i grad_i C = 0: no net translation
}

// The volume gradients sum to zero and their moments sum to zero (C is invariant under
// translation and rotation), so one projection carries no net linear or angular impulse.
TEST(VolumeKernel, CorrectionCarriesNoNetLinearOrAngularImpulse) {
  std::mt19937 rng(8);
  for (int trial = 0; trial < 50; ++trial) {
    Vec3 p[4];
    float m[4], w[4];
    for (int i = 0; i < 4; ++i) {
      p[i] = randomVec(rng, 1);
      m[i] = uniform(rng, 0.1f, 10);
      w[i] = 1 / m[i];
    }
    float lambda = 0.0f;
    Vec3 corr[4];
    solveVolume(p, w, 0.05f, 0.0f, lambda, corr);
    Vec3 lin = Vec3::Zero(), ang = Vec3::Zero();
    float scale = 0.0f, scaleL = 0.0f;
    for (int i = 0; i < 4; ++i) {
      lin += m[i] * corr[i];
      ang += m[i] * p[i].cross(corr[i]);
      scale += m[i] * corr[i].norm();
      scaleL += m[i] * p[i].norm() * corr[i].norm();
    }
    EXPECT_LT(lin.norm(), 1e-5f * scale);
    EXPECT_LT(ang.norm(), 1e-5f * scaleL);
  }
}

TEST(RotationExtraction, RecoversTheRotationOfAStretchedRotation) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 30; ++trial) {
    const Quat r0 =
        Quat(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1))
            .normalized();
    Mat3 s = Mat3::Identity();
    s.diagonal() = Vec3(uniform(rng, 0.5f, 2), uniform(rng, 0.5f, 2), uniform(rng, 0.5f, 2));
    const Mat3 a = r0.toRotationMatrix() * s;
    Quat q = Quat::Identity();
    extractRotation(a, q, 100);
    EXPECT_LT(q.angularDistance(r0), 1e-3f) << "trial " << trial;
    EXPECT_NEAR(q.norm(), 1.0f, 1e-6f);
  }
}

TEST(RotationExtraction, CoplanarAndCollinearClustersStayFinite) {
  const Quat r0(Eigen::AngleAxisf(0.7f, Vec3(1, 2, 3).normalized()));
  Mat3 planar = Mat3::Zero();  // rank 2: particles in a plane
  planar.col(0) = Vec3::UnitX();
  planar.col(1) = Vec3::UnitY();
  planar = (r0.toRotationMatrix() * planar).eval();
  Quat q = Quat::Identity();
  extractRotation(planar, q, 100);
  EXPECT_TRUE(q.coeffs().allFinite());
  EXPECT_LT(q.angularDistance(r0), 1e-3f);  // a plane fixes the rotation completely

  Mat3 line = Mat3::Zero();  // rank 1
  line.col(0) = r0 * Vec3::UnitX();
  Quat q2 = Quat::Identity();
  extractRotation(line, q2, 100);
  EXPECT_TRUE(q2.coeffs().allFinite());
  EXPECT_LT(((q2 * Vec3::UnitX()) - (r0 * Vec3::UnitX())).norm(), 1e-3f);  // the axis is right

  Quat q3 = Quat::Identity();
  extractRotation(Mat3::Zero(), q3, 100);  // collapsed: stays at the warm start
  EXPECT_TRUE(q3.isApprox(Quat::Identity()));

  Mat3 inverted = -r0.toRotationMatrix();  // reflected through the origin
  Quat q4 = Quat::Identity();
  extractRotation(inverted, q4, 100);
  EXPECT_TRUE(q4.coeffs().allFinite());
  EXPECT_NEAR(q4.norm(), 1.0f, 1e-6f);
}

}  // namespace
}  // namespace chimera::pbd
