// game_example: a character-less first-person "shoot at a tower" loop, headless. Each frame the
// player aims with rayCast, every kShotEvery frames fires a ball along the aim, a kinematic door
// slides across the line of fire, and contact events count the hits; tower boxes turn to
// particles when hit hard and back to rigid at rest. A sensor on the ground counts fallen boxes.
//
//   game_example [--frames N]      (default 600 = 10 s at 60 Hz)
//
// Prints each hit as it happens and a summary line at the end (checked by a ctest test).
#include <chimera/hybrid/hybrid.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <vector>

using namespace chimera;

namespace {

constexpr int kShotEvery = 30;       // frames between shots
constexpr float kBallSpeed = 25.0f;  // m/s
constexpr float kBoxHalf = 0.25f;    // tower boxes, m
const Vec3 kEye(0.0f, 1.2f, 9.0f);   // the player's eye
const Vec3 kTowerBase(0.0f, 0.0f, 0.0f);

BodyDef towerBox(const Vec3& at) {
  BodyDef d;
  d.shape = bridge::ShapeDesc::box(Vec3::Constant(kBoxHalf));
  d.mass = 2.0f;
  d.pose.position = at;
  d.material = {0.6f, 0.1f};
  d.policies.impact.enabled = true;  // particles when hit hard ...
  d.policies.impact.threshold = 2.0f;
  d.policies.rest.enabled = true;  // ... rigid again once at rest
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 600;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--frames" && i + 1 < argc) {
      frames = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: game_example [--frames N]\n");
      return 2;
    }
  }
  try {
    HybridWorld world;
    world.addStaticPlane(Vec3::UnitY(), 0.0f, {0.8f, 0.1f});
    // The "rubble" sensor: a thin slab on the ground around the tower's foot (boxes standing
    // in the bottom row touch it too, so only upper boxes are counted as fallen).
    const StaticId rubble = world.addStaticBox(
        Vec3(3.0f, 0.05f, 3.0f), Pose{Vec3(0, 0.05f, 0), Quat::Identity()}, {}, {}, true);

    // The tower: 2 x 2 boxes a level, 5 levels.
    std::set<std::uint32_t> tower, upper;
    for (int level = 0; level < 5; ++level)
      for (int k = 0; k < 4; ++k) {
        const Vec3 at =
            kTowerBase + Vec3((k % 2 - 0.5f) * 2.02f * kBoxHalf, kBoxHalf + level * 2.0f * kBoxHalf,
                              (k / 2 - 0.5f) * 2.02f * kBoxHalf);
        const BodyId id = world.createBody(towerBox(at));
        tower.insert(id.index);
        if (level > 0) upper.insert(id.index);
      }

    // A kinematic door sliding across the line of fire, 3 m in front of the tower.
    BodyDef door;
    door.shape = bridge::ShapeDesc::box(Vec3(0.6f, 1.0f, 0.05f));
    door.mass = 50.0f;
    door.motion = Motion::Kinematic;
    door.pose.position = Vec3(-3.0f, 1.0f, 3.0f);
    const BodyId doorId = world.createBody(door);

    std::set<std::uint32_t> balls, fallen;
    int shots = 0, towerHits = 0, doorHits = 0, switches = 0, blockedAims = 0;
    for (int frame = 0; frame < frames; ++frame) {
      const float t = float(frame) * world.settings().fixedDt;
      // The door swings across x in [-3, 3] m with a 4 s period.
      const float x = -3.0f * std::cos(2.0f * 3.14159265f * t / 4.0f);
      world.setKinematicTarget(doorId, Pose{Vec3(x, 1.0f, 3.0f), Quat::Identity()});

      // Aim: sweep the tower's height, ask the world what is in the way.
      const Vec3 target(0.3f * std::sin(0.7f * t), 0.5f + 1.5f * (0.5f + 0.5f * std::sin(t)), 0);
      const Vec3 aim = (target - kEye).normalized();
      if (frame % kShotEvery == 0) {
        const auto hit = world.rayCast(kEye, 50.0f * aim);
        if (hit && hit->target.body == doorId) {
          ++blockedAims;  // the door is in the way: wait for the next chance
        } else {
          BodyDef ball;
          ball.shape = bridge::ShapeDesc::sphere(0.1f);
          ball.mass = 1.0f;
          ball.pose.position = kEye + 0.5f * aim;
          ball.linearVelocity = kBallSpeed * aim;
          ball.ccd = true;
          ball.policies.budget = false;
          balls.insert(world.createBody(ball).index);
          ++shots;
          if (!hit) std::printf("frame %4d: shot %d aimed at the sky\n", frame, shots);
          if (hit)
            std::printf("frame %4d: shot %d aimed at %s %u (%s) %.2f m away\n", frame, shots,
                        hit->target.body.isSet() ? "body" : "static",
                        hit->target.body.isSet() ? hit->target.body.index
                                                 : hit->target.staticGeometry.index,
                        hit->target.representation == Representation::Rigid ? "rigid" : "particles",
                        double(hit->fraction * 50.0f));
        }
      }

      const HybridStepReport& report = world.step();
      switches += int(report.switches.size());
      for (const ContactEvent& e : report.contacts) {
        if (e.phase != ContactPhase::Begin) continue;
        // A ball's first touch of a tower box or the door.
        const bool ballA = balls.count(e.a.index) > 0, ballB = balls.count(e.b.index) > 0;
        const BodyId other = ballA ? e.b : e.a;
        // A hit: a ball's first touch of a tower box with at least 1 N s (rolling balls
        // touching again count not).
        if ((ballA || ballB) && e.b.isSet() && tower.count(other.index) > 0 &&
            e.normalImpulse >= 1.0f) {
          ++towerHits;
          std::printf("frame %4d: hit tower box %u (%s), impulse %.2f N s\n", frame, other.index,
                      e.repA == Representation::Rigid && e.repB == Representation::Rigid
                          ? "rigid"
                          : "particles",
                      double(e.normalImpulse));
        } else if ((ballA || ballB) && other == doorId) {
          ++doorHits;
          std::printf("frame %4d: the door took a ball\n", frame);
        }
        // An upper box reaching the rubble sensor has fallen.
        if (e.staticId == rubble && upper.count(e.a.index) > 0 && fallen.insert(e.a.index).second)
          std::printf("frame %4d: tower box %u fell\n", frame, e.a.index);
      }
    }
    std::printf(
        "summary: %d frames, %d shots (%d held by the door), tower hit %d times, door hit %d "
        "times, %d switches, %zu boxes fell\n",
        frames, shots, blockedAims, towerHits, doorHits, switches, fallen.size());
  } catch (const Error& e) {
    std::fprintf(stderr, "game_example: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
