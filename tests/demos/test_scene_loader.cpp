// Scenes: every bundled scene loads and builds in every mode; a bad file is refused with its
// file, field and reason, and nothing is returned.
#include "scene_world.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace chimera::scenes {
namespace {

// A minimal valid scene with `body` as its only body (JSON object text).
std::string withBody(const std::string& body, const std::string& extra = "") {
  return R"({"name": "t", "static": [{"type": "plane"}], "bodies": [)" + body + "]" + extra + "}";
}

const std::string kBox =
    R"({"name": "b", "shape": {"type": "box", "half": [0.2, 0.2, 0.2]}, "mass": 1, "position": [0, 1, 0]})";

std::filesystem::path writeTemp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "chimera_demos_tests";
  std::filesystem::create_directories(dir);
  const auto file = dir / name;
  std::ofstream(file) << text;
  return file;
}

TEST(Scenes, EveryBundledSceneLoadsAndBuildsInEveryMode) {
  const std::vector<std::string> names = bundledSceneNames();
  for (const char* expected : {"drop", "lod", "pile", "rope", "showcase", "wall"})
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    const Scene s = loadBundledScene(name);
    EXPECT_EQ(s.name, name);
    EXPECT_FALSE(s.bodies.empty());
    EXPECT_FALSE(s.description.empty());
    for (Mode m : kAllModes) {
      SceneWorld w(s, m);
      for (int i = 0; i < 3; ++i) w.step();
      const Measures me = w.measure();
      EXPECT_TRUE(std::isfinite(me.energy()));
      EXPECT_GT(me.bodies, 0);
    }
  }
}

TEST(Scenes, ModesDecideTheRepresentations) {
  const Scene s = loadBundledScene("rope");
  SceneWorld rigid(s, Mode::Rigid), particles(s, Mode::Particles), hybrid(s, Mode::Hybrid);
  EXPECT_EQ(rigid.measure().particleBodies, 0);
  // The rope's two bodies stay rigid (ropes pin rigid bodies only); the ball is particles.
  EXPECT_EQ(particles.measure().particleBodies, 1);
  EXPECT_EQ(particles.measure().rigidBodies, 2);
  EXPECT_EQ(hybrid.measure().particleBodies, 0);
  EXPECT_EQ(rigid.ropes().size(), 1u);
  EXPECT_EQ(rigid.measure().particles, 13u);  // the rope: 12 segments
}

TEST(Scenes, GridCopiesABodyWithRowOffsets) {
  const Scene s = parseScene(
      withBody(R"({"name": "brick", "shape": {"type": "box", "half": [0.2, 0.1, 0.1]}, "mass": 1,
                   "position": [0, 0.1, 0], "grid": {"count": [3, 2, 1], "spacing": [0.5, 0.21, 0],
                   "rowOffset": 0.25}})"),
      "grid.json");
  SceneWorld w(s, Mode::Rigid);
  const std::vector<BodyId> ids = w.world().bodies();
  ASSERT_EQ(ids.size(), 6u);
  EXPECT_NEAR(w.world().centerOfMass(ids[4]).x(), 0.75f, 1e-5f);  // x = 1, row 1: + 0.25
  EXPECT_NEAR(w.world().centerOfMass(ids[4]).y(), 0.31f, 1e-5f);
}

// The pre-fracture and debris fields reach the body's ClusterSettings: seeds (body frame) or a
// count, the weakening, the small-fragment mode and the debris lifetime.
TEST(Scenes, PreFractureAndDebrisFieldsReachTheClusterSettings) {
  const Scene s = parseScene(
      withBody(R"({"name": "brick", "shape": {"type": "box", "half": [0.4, 0.2, 0.2]}, "mass": 1,
                   "position": [0, 1, 0], "cluster": {"model": "distanceNetwork", "breakable": true,
                   "breakStrain": 0.5, "minFragment": 4, "smallFragments": "debris",
                   "debrisLifetime": 0.75, "preFracture": {"seeds": [[-0.2, 0, 0], [0.2, 0, 0]],
                   "weakening": 0.25}}}, {"name": "b2", "shape": {"type": "box",
                   "half": [0.4, 0.2, 0.2]}, "mass": 1, "position": [2, 1, 0], "cluster":
                   {"model": "both", "breakable": true, "breakForce": 50, "preFracture":
                   {"pieces": 3}}})"),
      "prefracture.json");
  ASSERT_EQ(s.bodies.size(), 2u);
  const bridge::ClusterSettings& a = s.bodies[0].def.cluster;
  EXPECT_EQ(a.smallFragments, bridge::SmallFragments::Debris);
  EXPECT_EQ(a.debrisLifetime, 0.75f);
  ASSERT_EQ(a.preFracture.seeds.size(), 2u);
  EXPECT_EQ(a.preFracture.seeds[1], Vec3(0.2f, 0.0f, 0.0f));
  EXPECT_EQ(a.preFracture.weakening, 0.25f);
  const bridge::ClusterSettings& b = s.bodies[1].def.cluster;
  EXPECT_EQ(b.smallFragments, bridge::SmallFragments::Merge);
  EXPECT_EQ(b.preFracture.pieces, 3u);
  EXPECT_EQ(b.preFracture.weakening, bridge::PreFracture{}.weakening);
}

struct BadCase {
  const char* what;
  std::string text;
  std::string field;   // expected in the message
  std::string reason;  // expected in the message
};

TEST(Scenes, BadFilesNameTheFileTheFieldAndTheReason) {
  const BadCase cases[] = {
      {"malformed json", "{\"name\": \"t\", ", "(json)", "parse error"},
      {"not an object", "[1, 2]", "(top level)", "must be an object"},
      {"missing name", R"({"bodies": [)" + kBox + "]}", "name", "missing required field"},
      {"unknown top-level field", withBody(kBox, R"(, "bodys": [])"), "bodys", "unknown field"},
      {"no bodies", R"({"name": "t", "bodies": []})", "bodies", "at least one body"},
      {"negative mass",
       withBody(
           R"({"name": "b", "shape": {"type": "box", "half": [0.2, 0.2, 0.2]}, "mass": -1, "position": [0, 1, 0]})"),
       "bodies[0].mass", "must be > 0"},
      {"position not a vector",
       withBody(
           R"({"name": "b", "shape": {"type": "sphere", "radius": 0.2}, "mass": 1, "position": "up"})"),
       "bodies[0].position", "array of 3 numbers"},
      {"unknown shape",
       withBody(R"({"name": "b", "shape": {"type": "torus"}, "mass": 1, "position": [0, 1, 0]})"),
       "bodies[0].shape.type", "unknown shape \"torus\""},
      {"misspelt field in a shape",
       withBody(
           R"({"name": "b", "shape": {"type": "sphere", "raduis": 0.2}, "mass": 1, "position": [0, 1, 0]})"),
       "bodies[0].shape.raduis", "unknown field"},
      {"duplicate names", withBody(kBox + ", " + kBox), "bodies[1].name", "duplicate body name"},
      {"restitution out of range",
       withBody(
           R"({"name": "b", "shape": {"type": "sphere", "radius": 0.2}, "mass": 1, "position": [0, 1, 0],
                    "material": {"restitution": 1.5}})"),
       "bodies[0].material.restitution", "[0, 1]"},
      {"unknown representation",
       withBody(
           R"({"name": "b", "shape": {"type": "sphere", "radius": 0.2}, "mass": 1, "position": [0, 1, 0],
                    "representation": "fluid"})"),
       "bodies[0].representation", "unknown value \"fluid\""},
      {"fracture without breakable links",
       withBody(
           R"({"name": "b", "shape": {"type": "box", "half": [0.2, 0.2, 0.2]}, "mass": 1, "position": [0, 1, 0],
                    "policies": {"fracture": true}})"),
       "bodies[0].policies.fracture", "breakable"},
      {"rope to an unknown body",
       withBody(kBox,
                R"(, "ropes": [{"from": [0, 1, 0], "to": [1, 1, 0], "startBody": "nobody"}])"),
       "ropes[0].startBody", "no body named \"nobody\""},
      {"camera field of view",
       withBody(kBox, R"(, "camera": {"eye": [0, 1, 5], "target": [0, 0, 0], "fov": 200})"),
       "camera.fov", "(1, 170)"},
      {"grid count not an integer",
       withBody(
           R"({"name": "b", "shape": {"type": "sphere", "radius": 0.2}, "mass": 1, "position": [0, 1, 0],
                    "grid": {"count": [2.5, 1, 1], "spacing": [1, 0, 0]}})"),
       "bodies[0].grid.count", "integers"},
      {"pre-fracture weakening above 1",
       withBody(R"({"name": "b", "shape": {"type": "box", "half": [0.2, 0.2, 0.2]}, "mass": 1,
                    "position": [0, 1, 0], "cluster": {"model": "distanceNetwork", "breakable": true,
                    "breakStrain": 0.1, "preFracture": {"pieces": 3, "weakening": 2}}})"),
       "bodies[0].cluster.preFracture.weakening", "(0, 1]"},
      {"pre-fracture seed not a vector",
       withBody(R"({"name": "b", "shape": {"type": "box", "half": [0.2, 0.2, 0.2]}, "mass": 1,
                    "position": [0, 1, 0], "cluster": {"model": "distanceNetwork", "breakable": true,
                    "breakStrain": 0.1, "preFracture": {"seeds": [[0, 0, 0], [1, 2]]}}})"),
       "bodies[0].cluster.preFracture.seeds[1]", "array of 3 numbers"},
      {"pre-fracture without links",
       withBody(R"({"name": "b", "shape": {"type": "box", "half": [0.2, 0.2, 0.2]}, "mass": 1,
                    "position": [0, 1, 0], "cluster": {"preFracture": {"pieces": 3}}})"),
       "bodies[0].cluster.preFracture", "needs links"},
      {"unknown small-fragment mode",
       withBody(R"({"name": "b", "shape": {"type": "box", "half": [0.2, 0.2, 0.2]}, "mass": 1,
                    "position": [0, 1, 0], "cluster": {"smallFragments": "dust"}})"),
       "bodies[0].cluster.smallFragments", "unknown value \"dust\""},
      {"zero debris lifetime",
       withBody(R"({"name": "b", "shape": {"type": "box", "half": [0.2, 0.2, 0.2]}, "mass": 1,
                    "position": [0, 1, 0], "cluster": {"debrisLifetime": 0}})"),
       "bodies[0].cluster.debrisLifetime", "must be > 0"},
      // Refused by HybridWorld itself (a box smaller than one particle cannot be sampled): the
      // loader builds the scene once, so this is found at load time too.
      {"body that cannot be sampled",
       withBody(R"({"name": "tiny", "shape": {"type": "box", "half": [0.01, 0.01, 0.01]}, "mass": 1,
                    "position": [0, 1, 0], "cluster": {"radius": 0.05}})"),
       "bodies[0] (tiny)", ""},
  };
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.what);
    const auto file = writeTemp("bad.json", c.text);
    try {
      (void)loadScene(file);
      ADD_FAILURE() << "accepted";
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(file.string() + ": "), std::string::npos) << m;
      EXPECT_NE(m.find(c.field), std::string::npos) << m;
      EXPECT_NE(m.find(c.reason), std::string::npos) << m;
    }
  }
}

TEST(Scenes, MissingFilesAndUnknownScenesAreRefused) {
  EXPECT_THROW((void)loadScene("/nonexistent/scene.json"), Error);
  try {
    (void)loadBundledScene("nosuchscene");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no such scene \"nosuchscene\""), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("drop"), std::string::npos) << "lists the bundled scenes";
  }
}

// The drop scene does what its description says in the hybrid run.
TEST(Scenes, DropTurnsToParticlesOnImpactAndRigidAtRest) {
  const Scene s = loadBundledScene("drop");
  SceneWorld w(s, Mode::Hybrid);
  std::vector<SwitchCause> causes;
  const int steps = int(s.seconds / s.settings.fixedDt);
  for (int i = 0; i < steps; ++i)
    for (const SwitchEvent& e : w.step().switches) causes.push_back(e.cause);
  ASSERT_GE(causes.size(), 2u);
  EXPECT_EQ(causes.front(), SwitchCause::Impact);
  EXPECT_EQ(causes.back(), SwitchCause::Rest);
  EXPECT_EQ(w.measure().particleBodies, 0);
}

}  // namespace
}  // namespace chimera::scenes
