// Debris (ClusterSettings::smallFragments = Debris) and the per-step budgets of fractures and
// switches (HybridSettings::maxFracturesPerStep, maxSwitchesPerStep).
#include "hybrid_fixtures.h"

#include <btBulletDynamicsCommon.h>

namespace chimera::test {
namespace {

// A brick (0.6 x 0.3 x 0.3 m, 3 kg) in particles, spinning at 15 rad/s about z in free flight,
// pre-fractured by two seeds: its +x+y+z corner and its centre. Links inside a piece hold
// 1000 N, links across pieces 1 N (weakening 1e-3), less than the centripetal pull on the
// corner piece (its mass ~0.3 kg at ~0.3 m: ~20 N), so the corner tears off in the first steps.
// With minFragment 12 and Debris the corner piece (fewer particles, asserted) becomes debris.
BodyDef spinningBrick(const Vec3& at,
                      bridge::SmallFragments mode = bridge::SmallFragments::Debris) {
  BodyDef d = boxDef(Vec3(0.3f, 0.15f, 0.15f), 3.0f, at, Representation::Particles);
  d.cluster.model = bridge::ClusterModel::DistanceNetwork;
  d.cluster.breakable = true;
  d.cluster.breakForce = 1000.0f;
  d.cluster.preFracture.seeds = {Vec3(0.3f, 0.15f, 0.15f), Vec3::Zero()};
  d.cluster.preFracture.weakening = 1e-3f;
  d.cluster.minFragmentParticles = 12;
  d.cluster.smallFragments = mode;
  d.cluster.debrisLifetime = 0.5f;
  d.policies.fracture.enabled = true;
  d.angularVelocity = Vec3(0, 0, 15.0f);
  return d;
}

std::size_t cornerPieceSize(const HybridWorld& w, BodyId id) {
  const auto t = w.clusterTemplate(id);
  return std::size_t(std::count(t->pieces.begin(), t->pieces.end(), 0u));
}

double cornerPieceMass(const HybridWorld& w, BodyId id) {
  const auto t = w.clusterTemplate(id);
  double m = 0.0;
  for (std::size_t i = 0; i < t->size(); ++i)
    if (t->pieces[i] == 0) m += t->masses[i];
  return m;
}

// The fracture tore the corner off as one debris piece beside one rigid fragment: the corner's
// particles and mass (1e-6 relative: float sums), momenta across it, debris included, to 1e-5
// relative (float state; the existing fracture tests hold 1e-4 and 1e-3 with a contact in the
// same step).
void expectCornerAsDebris(const FractureEvent& e, std::size_t corner, double cornerMass) {
  ASSERT_EQ(e.fragments.size(), 1u);
  EXPECT_EQ(e.debrisPieces, 1u);
  EXPECT_EQ(e.debrisParticles, corner);
  EXPECT_NEAR(e.debrisMass, cornerMass, 1e-6 * cornerMass);
  EXPECT_LE((e.linearMomentumAfter - e.linearMomentumBefore).norm(),
            1e-5 * e.linearMomentumBefore.norm());
  EXPECT_LE((e.angularMomentumAfter - e.angularMomentumBefore).norm(),
            1e-5 * e.angularMomentumBefore.norm());
}

struct DebrisRun {
  HybridWorld w;
  BodyId brick;
  std::vector<FractureEvent> fractures;
  int fractureStep = -1;
};

// Steps until the first fracture (at most 60 steps).
void runToFracture(DebrisRun& r) {
  for (int i = 0; i < 60 && r.fractures.empty(); ++i) {
    const HybridStepReport& rep = r.w.step();
    for (const FractureEvent& e : rep.fractures) r.fractures.push_back(e);
    if (!r.fractures.empty()) r.fractureStep = i;
  }
}

// The corner tears off as debris, not as a body: the fracture reports one rigid fragment and
// one debris piece of the corner's particles and mass (1e-6 relative: a float sum), the world
// has one body (the fragment) and one debris group; linear and angular momentum across the
// fracture, debris included, to 1e-5 relative (float state; the existing fracture tests hold
// 1e-4 and 1e-3 with a contact in the same step). Every debris particle then flies on the
// analytic parabola x0 + v0 t + g t^2 / 2 from its state at the end of the fracture's step:
// within 1e-4 m over 0.5 s (the sub-step predictor is exact for constant acceleration; what is
// left is float rounding of positions near 10 m, ~1e-6 m per sub-step over 300 sub-steps;
// measured 4.9e-6 m).
// After its lifetime (0.5 s = 30 steps after the fracture's step) the debris is gone in one step
// that reports it: 1 piece, its particles, its mass (1e-6), the momentum it carried (m (v0 + g
// t), 1e-4 relative: the float velocities of 30 steps of gravity), and its energy, which is the
// whole stage-1 entry of the ledger that step (1e-9 J: no switch or fracture in that step).
TEST(Debris, SmallPiecesFlyBallisticallyAndAreRemovedAfterTheirLifetime) {
  DebrisRun r;
  r.brick = r.w.createBody(spinningBrick(Vec3(0, 10, 0)));
  const std::size_t corner = cornerPieceSize(r.w, r.brick);
  std::printf("[ debris  ] corner piece %zu of %zu particles\n", corner,
              r.w.clusterTemplate(r.brick)->size());
  ASSERT_GT(corner, 0u);
  ASSERT_LT(corner, 12u) << "the corner piece must be under minFragment";
  const double cornerMass = cornerPieceMass(r.w, r.brick);
  runToFracture(r);
  ASSERT_EQ(r.fractures.size(), 1u) << "the corner never tore off";
  const FractureEvent& e = r.fractures[0];
  std::printf(
      "[ debris  ] fracture at step %d: %zu fragment(s), %u debris piece(s) of %u "
      "particles, %.4f kg\n",
      r.fractureStep, e.fragments.size(), e.debrisPieces, e.debrisParticles, e.debrisMass);
  expectCornerAsDebris(e, corner, cornerMass);
  ASSERT_EQ(e.fragments.size(), 1u);
  EXPECT_EQ(r.w.bodies().size(), 1u);
  EXPECT_EQ(r.w.representation(e.fragments[0]), Representation::Rigid);
  ASSERT_EQ(r.w.debrisGroups().size(), 1u);
  EXPECT_EQ(r.w.lastReport().debris.livePieces, 1u);
  EXPECT_EQ(r.w.lastReport().debris.liveParticles, corner);

  const pbd::ParticleWorld& pw = r.w.particleWorld();
  const pbd::GroupHandle g = r.w.debrisGroups()[0];
  const std::vector<Vec3> x0(pw.positions(g).begin(), pw.positions(g).end());
  const std::vector<Vec3> v0(pw.velocities(g).begin(), pw.velocities(g).end());
  const std::vector<float> m(pw.masses(g).begin(), pw.masses(g).end());
  const Vec3 grav = r.w.settings().gravity;
  const float dt = r.w.settings().fixedDt;
  double worst = 0.0;
  int removedAt = -1;
  DebrisReport removed;
  double ledgerCommands = 0.0;
  for (int k = 1; k <= 40 && removedAt < 0; ++k) {
    const HybridStepReport& rep = r.w.step();
    if (rep.debris.removedPieces > 0) {
      removedAt = k;
      removed = rep.debris;
      ledgerCommands = rep.energy.commands;
      break;
    }
    EXPECT_TRUE(rep.fractures.empty());
    ASSERT_EQ(r.w.debrisGroups().size(), 1u);
    const double t = double(k) * dt;
    const auto x = pw.positions(r.w.debrisGroups()[0]);
    for (std::size_t i = 0; i < x.size(); ++i) {
      const Eigen::Vector3d want =
          x0[i].cast<double>() + v0[i].cast<double>() * t + 0.5 * grav.cast<double>() * t * t;
      worst = std::max(worst, (x[i].cast<double>() - want).norm());
    }
  }
  std::printf("[ debris  ] parabola error %.2e m, removed after %d steps\n", worst, removedAt);
  EXPECT_LE(worst, 1e-4);
  EXPECT_EQ(removedAt, 30);
  EXPECT_TRUE(r.w.debrisGroups().empty());
  EXPECT_EQ(removed.removedPieces, 1u);
  EXPECT_EQ(removed.removedParticles, corner);
  EXPECT_EQ(removed.livePieces, 0u);
  EXPECT_NEAR(removed.removedMass, cornerMass, 1e-6 * cornerMass);
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double energy = 0.0;
  const double t = double(removedAt - 1) * dt;  // the debris' last step was removedAt - 1
  for (std::size_t i = 0; i < m.size(); ++i) {
    const Eigen::Vector3d v = v0[i].cast<double>() + grav.cast<double>() * t;
    p += double(m[i]) * v;
    const Eigen::Vector3d x =
        x0[i].cast<double>() + v0[i].cast<double>() * t + 0.5 * grav.cast<double>() * t * t;
    energy += 0.5 * double(m[i]) * v.squaredNorm() - double(m[i]) * grav.cast<double>().dot(x);
  }
  EXPECT_LE((removed.removedLinearMomentum - p).norm(), 1e-4 * p.norm());
  EXPECT_NEAR(removed.removedEnergy, energy, 1e-4 * std::abs(energy));
  EXPECT_NEAR(ledgerCommands, -removed.removedEnergy, 1e-9);
  EXPECT_EQ(pw.particleCount(), 0u);  // the fragment is rigid, the debris gone
}

// The same brick with SmallFragments::Merge: the corner joins the rest (it is the rest's only
// neighbour), so the brick does not fracture and no debris appears.
TEST(Debris, MergeModeKeepsTheCornerOnTheBrick) {
  DebrisRun r;
  r.brick = r.w.createBody(spinningBrick(Vec3(0, 10, 0), bridge::SmallFragments::Merge));
  runToFracture(r);
  EXPECT_TRUE(r.fractures.empty());
  EXPECT_TRUE(r.w.debrisGroups().empty());
  EXPECT_TRUE(r.w.contains(r.brick));
}

// A cracked body whose piece has come apart since the fracture fractures when it turns rigid
// (hybrid/README.md, "Cracked bodies"). The brick of the test above: its corner's weak links
// broke, the corner merged back at the fracture (it was still next to the brick), then the spin
// carried it off on its broken links. Asked to turn rigid after those 60 steps, the brick
// fractures instead: the brick as one rigid fragment and the corner as debris, momenta across
// it to 1e-5 relative (as expectCornerAsDebris), rather than a rigid body whose undamaged shape
// would pull the corner back from where it flew.
TEST(Fracture, ACrackedBodyWhosePieceFlewOffFracturesWhenItTurnsRigid) {
  DebrisRun r;
  r.brick = r.w.createBody(spinningBrick(Vec3(0, 10, 0), bridge::SmallFragments::Merge));
  const std::size_t corner = cornerPieceSize(r.w, r.brick);
  const double cornerMass = cornerPieceMass(r.w, r.brick);
  runToFracture(r);
  ASSERT_TRUE(r.fractures.empty());
  r.w.requestSwitch(r.brick, Representation::Rigid);
  const HybridStepReport& rep = r.w.step();
  EXPECT_TRUE(rep.switches.empty());
  ASSERT_EQ(rep.fractures.size(), 1u);
  expectCornerAsDebris(rep.fractures[0], corner, cornerMass);
  EXPECT_FALSE(r.w.contains(r.brick));
  EXPECT_EQ(r.w.representation(rep.fractures[0].fragments[0]), Representation::Rigid);
}

// A cracked body that holds together turns rigid in the shape its cracks left
// (hybrid/README.md, "Cracked bodies"): a breakable box (0.4 m, 2 kg, distance network, links
// break at 2 % strain) dropped in particles from 0.2 m onto the ground. The landing breaks 152
// links without splitting it (from 0.5 m it splits); it comes to rest dented (1.4 mm RMS from
// its undamaged shape) and the rest policy turns it rigid at step 45. Its template and rigid
// shape become the hull of its particles as they are (every original link kept, none broken),
// so the rigid fit moves no particle (measured 1.4e-8 m RMS; bound 1e-5 m, against 5e-4 m for
// the undamaged template), momenta carry over (the bridge's report, 1e-5 relative) without an
// energy gain, and the rigid box stays where it rested: over the next second its centre moves
// less than 2 mm (the contact allowance; measured 0.18 mm) and it does not start moving
// (< 1 cm/s; measured 3.8 mm/s, the settling of Bullet's contacts).
TEST(Fracture, ACrackedBodyThatHoldsTogetherTurnsRigidInItsDentedShape) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  BodyDef d = boxDef(Vec3::Constant(0.2f), 2.0f, Vec3(0, 0.4f, 0), Representation::Particles);
  d.cluster.model = bridge::ClusterModel::DistanceNetwork;
  d.cluster.breakable = true;
  d.cluster.breakStrain = 0.02f;
  d.policies.fracture.enabled = true;
  d.policies.rest.enabled = true;
  const BodyId box = w.createBody(d);
  const auto before = w.clusterTemplate(box);
  std::uint32_t broken = 0;
  double undamaged = 0.0;
  int fractures = 0, at = -1;
  SwitchEvent e;
  for (int i = 0; i < 300 && at < 0 && w.contains(box); ++i) {
    if (w.representation(box) == Representation::Particles) {
      const pbd::GroupHandle g = w.particleGroup(box);
      broken = 0;
      for (std::uint32_t l = 0; l < before->links.size(); ++l)
        broken += w.particleWorld().isBroken(g, l);
      undamaged = bridge::clusterToRigid(*before, w.particleWorld().positions(g),
                                         w.particleWorld().velocities(g))
                      .report.rmsFitDistance;
    }
    const HybridStepReport& rep = w.step();
    fractures += int(rep.fractures.size());
    for (const SwitchEvent& s : rep.switches)
      if (s.body == box) {
        e = s;
        at = i;
      }
  }
  std::printf(
      "[ cracked ] %u broken links, %d fractures; rest switch at step %d: fit RMS %.3g m "
      "(undamaged shape %.3g m)\n",
      broken, fractures, at, e.report.rmsFitDistance, undamaged);
  ASSERT_EQ(fractures, 0) << "the box split: choose a gentler drop";
  ASSERT_GT(broken, 0u) << "the landing broke no link: choose a harder drop";
  ASSERT_GE(at, 0) << "the box never came to rest";
  EXPECT_EQ(e.cause, SwitchCause::Rest);
  EXPECT_GT(undamaged, 5e-4);
  EXPECT_LT(e.report.rmsFitDistance, 1e-5);
  EXPECT_LE((e.report.linearMomentumAfter - e.report.linearMomentumBefore).norm(),
            1e-5 * std::max(1e-3, e.report.linearMomentumBefore.norm()));
  EXPECT_FALSE(e.report.energyGained);
  const auto after = w.clusterTemplate(box);
  ASSERT_NE(after, before);
  EXPECT_EQ(after->shape.type, bridge::ShapeType::ConvexHull);
  EXPECT_EQ(after->size(), before->size());
  EXPECT_EQ(after->links.size(), before->links.size());
  const Vec3 rested = w.transform(box).position;
  float fastest = 0.0f, moved = 0.0f;
  for (int i = 0; i < 60; ++i) {
    w.step();
    fastest = std::max(fastest, w.linearVelocity(box).norm());
    moved = std::max(moved, (w.transform(box).position - rested).norm());
  }
  std::printf("[ cracked ] after the switch: moved %.3g m, fastest %.3g m/s\n", moved, fastest);
  EXPECT_EQ(w.representation(box), Representation::Rigid);
  EXPECT_LT(moved, 2e-3f);
  EXPECT_LT(fastest, 0.01f);
}

// Merge mode, a piece that has already flown apart (issue 9, point 2): the same brick spinning at
// 150 rad/s instead of 15. The corner's weak links break in the first sub-steps and by the end of
// that step every one of them is longer than its rest length plus a particle diameter (the
// longest by 0.54 m; at 80 rad/s some are still within a diameter and the corner merges back),
// so it has no neighbour to merge into. It becomes
// debris, not a rigid body: one rigid fragment, no body under minFragment (12), one debris piece
// of the corner's particles and mass (1e-6 relative: float sums). Linear and angular momentum
// across the fracture, debris included, to 1e-5 relative (as the Debris-mode test above). After
// its lifetime the removal reports the debris' mass and the ledger's stage-1 entry is exactly
// minus its energy (1e-9 J); the fragment's mass plus the removed mass is the brick's (1e-6).
TEST(Debris, MergeModeTurnsAPieceThatFlewApartIntoDebris) {
  DebrisRun r;
  BodyDef d = spinningBrick(Vec3(0, 10, 0), bridge::SmallFragments::Merge);
  d.angularVelocity = Vec3(0, 0, 150.0f);
  r.brick = r.w.createBody(d);
  const std::size_t corner = cornerPieceSize(r.w, r.brick);
  ASSERT_LT(corner, 12u);
  const double cornerMass = cornerPieceMass(r.w, r.brick);
  runToFracture(r);
  ASSERT_EQ(r.fractures.size(), 1u) << "the corner never tore off";
  const FractureEvent& e = r.fractures[0];
  std::printf(
      "[ debris  ] merge mode, 150 rad/s: %zu fragment(s), %u debris piece(s) of %u particles\n",
      e.fragments.size(), e.debrisPieces, e.debrisParticles);
  expectCornerAsDebris(e, corner, cornerMass);
  ASSERT_EQ(e.fragments.size(), 1u);
  ASSERT_EQ(r.w.bodies().size(), 1u);
  for (BodyId f : r.w.bodies()) {
    ASSERT_NE(r.w.clusterTemplate(f), nullptr);
    EXPECT_GE(r.w.clusterTemplate(f)->size(), 12u) << "a rigid fragment under the minimum";
  }
  ASSERT_EQ(r.w.debrisGroups().size(), 1u);
  const double fragmentMass = r.w.mass(e.fragments[0]);
  DebrisReport removed;
  double ledgerCommands = 0.0;
  for (int k = 0; k < 40 && removed.removedPieces == 0; ++k) {
    const HybridStepReport& rep = r.w.step();
    removed = rep.debris;
    ledgerCommands = rep.energy.commands;
  }
  ASSERT_EQ(removed.removedPieces, 1u);
  EXPECT_EQ(removed.removedParticles, corner);
  EXPECT_NEAR(removed.removedMass, cornerMass, 1e-6 * cornerMass);
  EXPECT_NEAR(ledgerCommands, -removed.removedEnergy, 1e-9);
  EXPECT_NEAR(fragmentMass + removed.removedMass, 3.0, 1e-6 * 3.0);
  EXPECT_TRUE(r.w.debrisGroups().empty());
}

// A fragment's hull may not cover another body's particles. An L-shaped breakable body in
// particles (zero g) with a small particle box in its inner corner, 10 cm from both arms: the
// L's hull covers the box. A ball hits the tip of the horizontal arm; the links between the
// three pre-fracture pieces (tip, corner, upright) are weak, and the L comes apart into three
// fragments. Without the rule they are two hulls and a compound (a flat piece's spheres), and a
// hull that reaches over the box pushed it out at once: its velocity changed by 6.2 cm/s within
// 30 steps (the showcase's column, 18 cm deep in the base's hull, left at 2.5 m/s). With it, that
// fragment collides as the union of its particle spheres (a compound in Bullet): two compounds
// and one hull, and the box is not touched: its velocity changes by less than 1 mm/s (measured
// 6e-9 m/s, float noise; the bound is far below the 6 cm/s of the hull).
TEST(Fracture, AFragmentWhoseHullWouldCoverAnotherBodyCollidesAsItsSpheres) {
  HybridSettings settings;
  settings.gravity = Vec3::Zero();
  HybridWorld w(settings);
  BodyDef l;
  l.shape = bridge::ShapeDesc::compound(
      {{Pose{Vec3(0, 0, 0), Quat::Identity()}, bridge::ShapeDesc::box(Vec3(0.4f, 0.1f, 0.1f))},
       {Pose{Vec3(-0.3f, 0.4f, 0), Quat::Identity()},
        bridge::ShapeDesc::box(Vec3(0.1f, 0.3f, 0.1f))}});
  l.mass = 4.0f;
  l.representation = Representation::Particles;
  l.cluster.model = bridge::ClusterModel::DistanceNetwork;
  l.cluster.breakable = true;
  l.cluster.breakForce = 1e5f;
  l.cluster.preFracture.seeds = {Vec3(0.35f, 0, 0), Vec3(-0.3f, 0, 0), Vec3(-0.3f, 0.6f, 0)};
  l.cluster.preFracture.weakening = 1e-4f;
  l.policies.fracture.enabled = true;
  const BodyId body = w.createBody(l);
  const BodyId box = w.createBody(
      boxDef(Vec3::Constant(0.05f), 0.5f, Vec3(-0.05f, 0.25f, 0), Representation::Particles));
  BodyDef ball = boxDef(Vec3::Constant(0.1f), 2.0f, Vec3(0.3f, 0, -0.6f));
  ball.shape = bridge::ShapeDesc::sphere(0.1f);
  ball.linearVelocity = Vec3(0, 0, 10.0f);
  w.createBody(ball);
  std::vector<FractureEvent> fractures;
  Vec3 previous = Vec3::Zero();
  for (int i = 0; i < 60 && fractures.empty(); ++i) {
    previous = w.linearMomentum(box) / w.mass(box);
    for (const FractureEvent& e : w.step().fractures) fractures.push_back(e);
  }
  ASSERT_EQ(fractures.size(), 1u) << "the tip never tore off";
  ASSERT_FALSE(w.contains(body));
  int compounds = 0, hulls = 0;
  for (BodyId f : fractures[0].fragments) {
    const btCollisionShape* s = w.bulletBody(f)->getCollisionShape();
    compounds += s->isCompound();
    hulls += s->getShapeType() == CONVEX_HULL_SHAPE_PROXYTYPE;
  }
  std::printf("[ cover   ] %zu fragments: %d compound, %d hull\n", fractures[0].fragments.size(),
              compounds, hulls);
  EXPECT_EQ(compounds, 2);
  EXPECT_EQ(hulls, 1);
  // The box's velocity just before the fracture's step (it already drifts at ~1 cm/s then; not
  // asserted) against each of the next 30 steps.
  const Vec3 before = previous;
  float change = 0.0f;
  for (int k = 0; k < 30; ++k) {
    w.step();
    change = std::max(change, (w.linearMomentum(box) / w.mass(box) - before).norm());
  }
  std::printf("[ cover   ] box's velocity change over 30 steps after the fracture %.2e m/s\n",
              change);
  EXPECT_LT(change, 1e-3f);
}

// ---- budgets ----

// Six rigid boxes asked to turn to particles in one step, at most 2 switches per step: bodies
// 0 and 1 switch in the first step, 2 and 3 in the second, 4 and 5 in the third, and each
// report says how many are still queued (4, 2, 0). A box asked later with a lower index waits
// behind the boxes already deferred (the queue drains in the order it was filled).
TEST(Budget, SwitchesBeyondTheBudgetAreDeferredInOrder) {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  s.maxSwitchesPerStep = 2;
  HybridWorld w(s);
  std::vector<BodyId> ids;
  for (int i = 0; i < 7; ++i)
    ids.push_back(w.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(1.0f * i, 0, 0))));
  for (int i = 1; i < 7; ++i) w.requestSwitch(ids[i], Representation::Particles);
  std::vector<std::vector<std::uint32_t>> switched;
  std::vector<std::uint32_t> deferred;
  for (int step = 0; step < 4; ++step) {
    if (step == 1) w.requestSwitch(ids[0], Representation::Particles);  // lower index, later
    const HybridStepReport& r = w.step();
    switched.emplace_back();
    for (const SwitchEvent& e : r.switches) switched.back().push_back(e.body.index);
    deferred.push_back(r.deferredSwitches);
  }
  const std::vector<std::vector<std::uint32_t>> want = {{ids[1].index, ids[2].index},
                                                        {ids[3].index, ids[4].index},
                                                        {ids[5].index, ids[6].index},
                                                        {ids[0].index}};
  EXPECT_EQ(switched, want);
  EXPECT_EQ(deferred, (std::vector<std::uint32_t>{4, 3, 1, 0}));
  for (BodyId id : ids) EXPECT_EQ(w.representation(id), Representation::Particles);
}

// Three spinning bricks that all tear in the same step, at most 1 fracture per step: they
// fracture in three consecutive steps in ascending body order, the reports saying 2, 1, 0 still
// queued; every fracture keeps momentum (1e-5 relative, as above). Two runs give bit-identical
// state hashes every step (deferral is deterministic), and a budget above the work (10) gives
// the same hashes as no budget (0, the default): the budget changes nothing until it binds.
TEST(Budget, FracturesBeyondTheBudgetAreDeferredInOrderAndDeterministic) {
  auto run = [](std::uint32_t budget, std::vector<std::uint64_t>* hashes,
                std::vector<std::pair<int, std::uint32_t>>* order,
                std::vector<std::uint32_t>* deferred) {
    HybridSettings s;
    s.maxFracturesPerStep = budget;
    HybridWorld w(s);
    std::vector<BodyId> ids;
    for (int i = 0; i < 3; ++i) ids.push_back(w.createBody(spinningBrick(Vec3(3.0f * i, 10, 0))));
    for (int step = 0; step < 60; ++step) {
      const HybridStepReport& r = w.step();
      for (const FractureEvent& e : r.fractures) {
        if (order) order->push_back({step, e.parent.index});
        EXPECT_LE((e.linearMomentumAfter - e.linearMomentumBefore).norm(),
                  1e-5 * e.linearMomentumBefore.norm());
      }
      if (deferred && !r.fractures.empty()) deferred->push_back(r.deferredFractures);
      hashes->push_back(w.stateHash());
    }
  };
  std::vector<std::uint64_t> a, b, none, wide;
  std::vector<std::pair<int, std::uint32_t>> order;
  std::vector<std::uint32_t> deferred;
  run(1, &a, &order, &deferred);
  run(1, &b, nullptr, nullptr);
  run(0, &none, nullptr, nullptr);
  run(10, &wide, nullptr, nullptr);
  ASSERT_EQ(order.size(), 3u);
  std::printf("[ budget  ] fractures at steps %d %d %d\n", order[0].first, order[1].first,
              order[2].first);
  EXPECT_EQ(order[1].first, order[0].first + 1);
  EXPECT_EQ(order[2].first, order[0].first + 2);
  EXPECT_LT(order[0].second, order[1].second);
  EXPECT_LT(order[1].second, order[2].second);
  EXPECT_EQ(deferred, (std::vector<std::uint32_t>{2, 1, 0}));
  EXPECT_EQ(a, b);
  EXPECT_EQ(none, wide);
  EXPECT_NE(a, none);  // the budget did bind
}

// A snapshot taken right after a fracture, with one debris piece flying and two fractures
// deferred by the budget, holds both: a restored world has the same debris (count, particles,
// mass), the same deferred fractures, which then land in the same later steps as in the original,
// and removes the debris in the same step; two restores evolve bit-identically, and saving a
// restored world gives the same bytes.
TEST(Budget, SnapshotsKeepDebrisAndDeferredFractures) {
  HybridSettings s;
  s.maxFracturesPerStep = 1;
  HybridWorld w(s);
  for (int i = 0; i < 3; ++i) w.createBody(spinningBrick(Vec3(3.0f * i, 10, 0)));
  int step = 0;
  while (step < 60 && w.step().fractures.empty()) ++step;
  ASSERT_EQ(w.debrisGroups().size(), 1u);
  ASSERT_EQ(w.lastReport().deferredFractures, 2u);
  const std::vector<std::uint8_t> bytes = w.saveSnapshot();
  HybridWorld a, b;
  a.restoreSnapshot(bytes);
  b.restoreSnapshot(bytes);
  EXPECT_EQ(a.saveSnapshot(), bytes);
  ASSERT_EQ(a.debrisGroups().size(), 1u);
  EXPECT_EQ(a.particleWorld().positions(a.debrisGroups()[0]).size(),
            w.particleWorld().positions(w.debrisGroups()[0]).size());
  EXPECT_EQ(a.particleWorld().mass(a.debrisGroups()[0]),
            w.particleWorld().mass(w.debrisGroups()[0]));
  // Fracture and debris-removal steps of each world after the snapshot.
  auto events = [](HybridWorld& x, std::vector<std::uint64_t>* hashes) {
    std::vector<std::pair<int, int>> e;  // (step, fractures) and (step, -removed pieces)
    for (int k = 0; k < 40; ++k) {
      const HybridStepReport& r = x.step();
      if (!r.fractures.empty()) e.push_back({k, int(r.fractures.size())});
      if (r.debris.removedPieces > 0) e.push_back({k, -int(r.debris.removedPieces)});
      if (hashes) hashes->push_back(x.stateHash());
    }
    return e;
  };
  std::vector<std::uint64_t> ha, hb;
  const auto original = events(w, nullptr), ea = events(a, &ha), eb = events(b, &hb);
  EXPECT_EQ(ha, hb);
  EXPECT_EQ(ea, eb);
  EXPECT_EQ(ea, original);
  ASSERT_GE(original.size(), 3u);  // the two deferred fractures and the debris removal
}

}  // namespace
}  // namespace chimera::test
