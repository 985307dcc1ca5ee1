// chimera-demo (headless): three spinning clusters dropped on the ground.
//
// Each cluster is a 4 x 4 x 4 cube of particles held rigid by one shape-matching constraint
// (stiffness 1), released at a different height with its own spin. The world steps at 60 Hz
// with 10 sub-steps for 5 s of simulated time (or the seconds given as the first argument) and
// prints, once per simulated second, the totals over all clusters: kinetic, potential and total
// energy, linear momentum, the magnitude of the angular momentum about the common centre of
// mass, and the deepest penetration of a particle below the ground seen during that second.
//
// What to expect: energy is constant in free fall (up to the first landing), then drops at each
// landing (restitution 0.2, friction) until the cubes rest; momentum follows gravity until the
// ground pushes back; penetration stays a fraction of a millimetre.

#include <chimera/pbd/particle_world.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

namespace pbd = chimera::pbd;

constexpr float kRadius = 0.05f;            // m, particle radius
constexpr float kSpacing = 2.0f * kRadius;  // m, particles touch in the rest shape
constexpr int kSide = 4;                    // particles per cube edge
constexpr float kParticleMass = 0.1f;       // kg
constexpr int kRate = 60;                   // steps per second

struct ClusterSpec {
  pbd::Vec3 lowestCorner;  // m, centre of the lowest-corner particle
  pbd::Vec3 velocity;      // m/s
  pbd::Vec3 spin;          // rad/s, about the cube's centre
};

pbd::GroupDef cube(const ClusterSpec& spec, const pbd::Material& material) {
  pbd::GroupDef def;
  const float half = 0.5f * kSpacing * static_cast<float>(kSide - 1);
  const pbd::Vec3 centre = spec.lowestCorner + pbd::Vec3::Constant(half);
  for (int k = 0; k < kSide; ++k) {
    for (int j = 0; j < kSide; ++j) {
      for (int i = 0; i < kSide; ++i) {
        pbd::ParticleDef p;
        p.position =
            spec.lowestCorner + kSpacing * pbd::Vec3(static_cast<float>(i), static_cast<float>(j),
                                                     static_cast<float>(k));
        p.velocity = spec.velocity + spec.spin.cross(p.position - centre);
        p.mass = kParticleMass;
        p.radius = kRadius;
        def.particles.push_back(p);
      }
    }
  }
  pbd::ShapeMatchDef rigid;  // all particles of the group
  rigid.stiffness = 1.0f;
  def.shapeMatches.push_back(rigid);
  def.material = material;
  return def;
}

struct Totals {
  float kinetic = 0.0f;    // J
  float potential = 0.0f;  // J, zero at y = 0
  pbd::Vec3 momentum = pbd::Vec3::Zero();
  float angularMomentum = 0.0f;  // |L| about the common centre of mass
};

Totals measure(const pbd::ParticleWorld& world, const std::vector<pbd::GroupHandle>& groups) {
  Totals t;
  const pbd::Vec3 g = world.settings().gravity;
  float mass = 0.0f;
  pbd::Vec3 weighted = pbd::Vec3::Zero();
  for (pbd::GroupHandle h : groups) {
    t.kinetic += world.kineticEnergy(h);
    t.momentum += world.linearMomentum(h);
    const auto x = world.positions(h);
    const auto m = world.masses(h);
    for (std::size_t i = 0; i < x.size(); ++i) t.potential -= m[i] * g.dot(x[i]);
    mass += world.mass(h);
    weighted += world.mass(h) * world.centerOfMass(h);
  }
  const pbd::Vec3 com = weighted / mass;
  pbd::Vec3 l = pbd::Vec3::Zero();
  for (pbd::GroupHandle h : groups) l += world.angularMomentum(h, com);
  t.angularMomentum = l.norm();
  return t;
}

// Deepest penetration of a particle sphere below the ground plane y = 0, m (0 when none).
float penetration(const pbd::ParticleWorld& world, const std::vector<pbd::GroupHandle>& groups) {
  float deepest = 0.0f;
  for (pbd::GroupHandle h : groups) {
    const auto x = world.positions(h);
    const auto r = world.radii(h);
    for (std::size_t i = 0; i < x.size(); ++i) deepest = std::max(deepest, r[i] - x[i].y());
  }
  return deepest;
}

void printRow(int second, const Totals& t, float deepest) {
  std::printf("%6d %10.4f %10.4f %10.4f %9.4f %9.4f %9.4f %10.5f %10.4f\n", second, t.kinetic,
              t.potential, t.kinetic + t.potential, t.momentum.x(), t.momentum.y(), t.momentum.z(),
              t.angularMomentum, 1000.0f * deepest);
}

}  // namespace

int main(int argc, char** argv) {
  int seconds = 5;
  if (argc > 1) {
    seconds = std::atoi(argv[1]);
    if (seconds < 1 || seconds > 3600) {
      std::fprintf(stderr, "usage: %s [seconds, 1..3600; default 5]\n", argv[0]);
      return 2;
    }
  }

  pbd::WorldSettings settings;
  settings.substeps = 10;
  pbd::ParticleWorld world(settings);
  pbd::Material material;
  material.staticFriction = 0.6f;
  material.kineticFriction = 0.5f;
  material.restitution = 0.2f;
  world.addCollider(pbd::Collider::plane(pbd::Vec3::UnitY(), 0.0f, material));

  const std::array<ClusterSpec, 3> specs = {{
      {pbd::Vec3(-1.0f, 0.5f, 0.0f), pbd::Vec3(0.5f, 0.0f, 0.0f), pbd::Vec3(0.0f, 0.0f, 3.0f)},
      {pbd::Vec3(0.0f, 1.5f, -0.2f), pbd::Vec3(0.0f, 0.0f, 0.0f), pbd::Vec3(2.0f, 1.0f, 0.0f)},
      {pbd::Vec3(1.0f, 2.5f, 0.2f), pbd::Vec3(-0.3f, 1.0f, 0.0f), pbd::Vec3(0.0f, 4.0f, 1.5f)},
  }};
  std::vector<pbd::GroupHandle> groups;
  for (const ClusterSpec& s : specs) groups.push_back(world.addGroup(cube(s, material)));

  std::printf(
      "chimera-demo: %zu clusters of %d particles (shape matching, k = 1) dropped on "
      "the ground; %d Hz, %d sub-steps, %d s\n",
      groups.size(), kSide * kSide * kSide, kRate, settings.substeps, seconds);
  std::printf("%6s %10s %10s %10s %9s %9s %9s %10s %10s\n", "t [s]", "KE [J]", "PE [J]", "E [J]",
              "px", "py", "pz", "|L|", "pen [mm]");
  std::printf("%6s %10s %10s %10s %9s %9s %9s %10s %10s\n", "", "", "", "", "[kg m/s]", "", "",
              "[kg m2/s]", "(max)");
  printRow(0, measure(world, groups), penetration(world, groups));

  const float dt = 1.0f / static_cast<float>(kRate);
  int quarantined = 0;
  for (int second = 1; second <= seconds; ++second) {
    float deepest = 0.0f;
    for (int i = 0; i < kRate; ++i) {
      quarantined += static_cast<int>(world.step(dt).quarantined.size());
      deepest = std::max(deepest, penetration(world, groups));
    }
    printRow(second, measure(world, groups), deepest);
  }

  std::printf("\nfinal cluster centres of mass (a resting cube's is %.3f m above the ground):\n",
              kRadius + 0.5f * kSpacing * static_cast<float>(kSide - 1));
  for (std::size_t i = 0; i < groups.size(); ++i) {
    const pbd::Vec3 c = world.centerOfMass(groups[i]);
    std::printf("  cluster %zu: (%7.3f, %7.3f, %7.3f) m, speed %.4f m/s\n", i, c.x(), c.y(), c.z(),
                (world.linearMomentum(groups[i]) / world.mass(groups[i])).norm());
  }
  if (quarantined > 0) {
    std::printf("warning: %d quarantine events (non-finite state)\n", quarantined);
    return 1;
  }
  return 0;
}
