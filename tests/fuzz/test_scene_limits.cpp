// The scene loader enforces every limit of chimera/hybrid/limits.h with "file: field: reason
// (limit)", and turns whatever the JSON library throws into the same chimera::Error (a number
// beyond double range, 1e400, used to end the program through std::terminate).
#include "scene.h"

#include <chimera/hybrid/limits.h>

#include <gtest/gtest.h>

#include <string>

namespace chimera::scenes {
namespace {

std::string scene(const std::string& body, const std::string& extra = "") {
  return R"({"name": "t", "static": [{"type": "plane"}], "bodies": [)" + body + "]" + extra + "}";
}

// A box body with `fields` added (JSON members, leading comma included).
std::string box(const std::string& fields = "", const std::string& half = "[0.2, 0.2, 0.2]") {
  return R"({"name": "b", "shape": {"type": "box", "half": )" + half +
         R"(}, "mass": 1, "position": [0, 1, 0])" + fields + "}";
}

std::string refusal(const std::string& text) {
  try {
    (void)parseScene(text, "limits.json");
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("WRONG EXCEPTION TYPE: ") + e.what();
  }
  return "ACCEPTED";
}

struct Case {
  const char* what;
  std::string text;
  std::string field;  // "limits.json: <field>: " must start the message
  std::string limit;  // must appear in it
};

void expectAll(const std::vector<Case>& cases) {
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string m = refusal(c.text);
    EXPECT_EQ(m.rfind("limits.json: " + c.field + ": ", 0), 0u) << m;
    EXPECT_NE(m.find(c.limit), std::string::npos) << m;
  }
}

TEST(SceneLimits, TheFourReportedCasesAreRefusedWithTheirField) {
  expectAll({
      // Beyond double range: the JSON library throws out_of_range while parsing.
      {"mass 1e400",
       scene(
           R"({"name": "b", "shape": {"type": "sphere", "radius": 0.2}, "mass": 1e400, "position": [0, 1, 0]})"),
       "bodies[0].mass", "out of range"},
      {"dt 1e-9", scene(box(), R"(, "world": {"dt": 1e-9})"), "world.dt", "kMinDt"},
      {"body at 1e30",
       scene(
           R"({"name": "b", "shape": {"type": "sphere", "radius": 0.2}, "mass": 1, "position": [1e30, 0, 0]})"),
       "bodies[0].position", "kMaxCoordinate"},
      {"gravity 1e30", scene(box(), R"(, "world": {"gravity": [0, -1e30, 0]})"), "world.gravity",
       "kMaxGravity"},
  });
}

TEST(SceneLimits, JsonLibraryErrorsBecomeLoaderErrors) {
  expectAll({
      {"syntax", R"({"name": "t", )", "(json)", "malformed JSON"},
      {"overflow inside an array", scene(box(R"(, "velocity": [0, 1e400, 0])")),
       "bodies[0].velocity[1]", "out of range"},
      {"overflow in a later body",
       scene(box() + R"(, {"name": "c", "shape": {"type": "box", "half": [0.2, -1e999, 0.2]}})"),
       "bodies[1].shape.half[1]", "out of range"},
      {"bad escape in a string", R"({"name": "\uZZZZ"})", "name", "malformed JSON"},
      {"ill-formed UTF-8", std::string("{\"name\": \"\xff\"}"), "name", "malformed JSON"},
      {"huge integer", scene(box(), R"(, "world": {"substeps": 123456789012345678901234567890})"),
       "world.substeps", "integer"},
  });
}

TEST(SceneLimits, EveryLimitIsEnforcedByTheLoader) {
  const std::string sphere =
      R"({"name": "s", "shape": {"type": "sphere", "radius": 0.2}, "position": [0, 1, 0], )";
  expectAll({
      {"mass above", scene(sphere + R"("mass": 2e6})"), "bodies[0].mass", "kMaxMass"},
      {"mass below", scene(sphere + R"("mass": 1e-4})"), "bodies[0].mass", "kMinMass"},
      {"position", scene(box(), "").replace(scene(box(), "").find("[0, 1, 0]"), 9, "[0, 1, 1.5e4]"),
       "bodies[0].position", "kMaxCoordinate"},
      {"speed", scene(box(R"(, "velocity": [0, 0, 1001])")), "bodies[0].velocity", "kMaxSpeed"},
      {"angular speed", scene(box(R"(, "angularVelocity": [2000, 0, 0])")),
       "bodies[0].angularVelocity", "kMaxAngularSpeed"},
      {"half too big", scene(box("", "[0.2, 1001, 0.2]")), "bodies[0].shape.half", "kMaxSize"},
      {"half too small", scene(box("", "[0.2, 0.0005, 0.2]")), "bodies[0].shape.half", "kMinSize"},
      {"radius too small",
       scene(
           R"({"name": "s", "shape": {"type": "sphere", "radius": 1e-4}, "mass": 1, "position": [0, 1, 0]})"),
       "bodies[0].shape.radius", "kMinSize"},
      {"half height too big",
       scene(
           R"({"name": "s", "shape": {"type": "capsule", "radius": 0.1, "halfHeight": 2000}, "mass": 1, "position": [0, 1, 0]})"),
       "bodies[0].shape.halfHeight", "kMaxSize"},
      {"cylinder half height too small",
       scene(
           R"({"name": "s", "shape": {"type": "cylinder", "radius": 0.1, "halfHeight": 1e-4}, "mass": 1, "position": [0, 1, 0]})"),
       "bodies[0].shape.halfHeight", "kMinSize"},
      {"particle radius", scene(box(R"(, "cluster": {"radius": 1e-4})")),
       "bodies[0].cluster.radius", "kMinSize"},
      {"friction", scene(box(R"(, "material": {"friction": 11})")), "bodies[0].material.friction",
       "kMaxFriction"},
      {"grid copies", scene(box(R"(, "grid": {"count": [101, 100, 1], "spacing": [0.5, 0.5, 0]})")),
       "bodies[0].grid.count", "kMaxBodies"},
      {"grid beyond the world",
       scene(box(R"(, "grid": {"count": [3, 1, 1], "spacing": [6000, 0, 0]})")),
       "bodies[0].grid.spacing", "kMaxCoordinate"},
      {"bodies in total",
       scene(box(R"(, "grid": {"count": [100, 60, 1], "spacing": [0.5, 0.5, 0]})") + ", " +
             box(R"(, "grid": {"count": [100, 60, 1], "spacing": [0.5, 0.5, 0]})")
                 .replace(10, 1, "c")),
       "bodies", "kMaxBodies"},
      // 9 copies of 125,000 particles (a 1 m cube at 1 cm): each within a cluster's cap.
      {"particles in total",
       scene(box(
           R"(, "cluster": {"radius": 0.01}, "grid": {"count": [3, 3, 1], "spacing": [1.5, 1.5, 0]})",
           "[0.5, 0.5, 0.5]")),
       "bodies[0] (b)", "kMaxParticles"},
      {"static box half",
       scene(box(), "").replace(scene(box(), "").find(R"({"type": "plane"})"), 17,
                                R"({"type": "box", "half": [2e4, 1, 1], "position": [0, 0, 0]})"),
       "static[0].half", "kMaxStaticSize"},
      {"static box position",
       scene(box(), "").replace(scene(box(), "").find(R"({"type": "plane"})"), 17,
                                R"({"type": "box", "half": [1, 1, 1], "position": [0, -2e4, 0]})"),
       "static[0].position", "kMaxCoordinate"},
      {"plane offset",
       scene(box(), "").replace(scene(box(), "").find(R"({"type": "plane"})"), 17,
                                R"({"type": "plane", "offset": -1e5})"),
       "static[0].offset", "kMaxCoordinate"},
      {"dt above", scene(box(), R"(, "world": {"dt": 0.2})"), "world.dt", "kMaxDt"},
      {"substeps", scene(box(), R"(, "world": {"substeps": 101})"), "world.substeps", "100"},
      {"solver iterations", scene(box(), R"(, "world": {"solverIterations": 1001})"),
       "world.solverIterations", "1000"},
      {"gravity", scene(box(), R"(, "world": {"gravity": [0, -1001, 0]})"), "world.gravity",
       "kMaxGravity"},
      {"seconds", scene(box(), R"(, "seconds": 3601)"), "seconds", "kMaxRunSeconds"},
      {"steps per run", scene(box(), R"(, "seconds": 3000, "world": {"dt": 0.001})"), "seconds",
       "kMaxStepsPerRun"},
      {"rope end", scene(box(), R"(, "ropes": [{"from": [0, 1, 0], "to": [0, 2e4, 0]}])"),
       "ropes[0].to", "kMaxCoordinate"},
      {"rope mass",
       scene(box(), R"(, "ropes": [{"from": [0, 1, 0], "to": [0, 2, 0], "mass": 1e-4}])"),
       "ropes[0].mass", "kMinMass"},
      {"rope radius",
       scene(box(), R"(, "ropes": [{"from": [0, 1, 0], "to": [0, 2, 0], "radius": 2000}])"),
       "ropes[0].radius", "kMaxSize"},
      {"region centre",
       scene(box(), R"(, "regionOfInterest": {"from": [-2e4, 0, 0], "radius": 1})"),
       "regionOfInterest.from", "kMaxCoordinate"},
      {"region radius", scene(box(), R"(, "regionOfInterest": {"from": [0, 0, 0], "radius": 3e4})"),
       "regionOfInterest.radius", "kMaxCoordinate"},
  });
}

}  // namespace
}  // namespace chimera::scenes
