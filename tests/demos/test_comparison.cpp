// The comparison runner: a short run of a scene writes every file, with the expected columns
// and fields, readable PNG plots and non-blank rendered frames; chimera-demo does the same from
// the command line and refuses bad usage.
#include "draw_list.h"
#include "plot.h"
#include "report_files.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

namespace chimera::compare {
namespace {

std::filesystem::path freshDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "chimera_demos_tests" / name;
  std::filesystem::remove_all(dir);
  return dir;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  for (std::string f; std::getline(s, f, ',');) out.push_back(f);
  return out;
}

// Distinct colours in an image: a blank (or uniform) image has one or two.
std::size_t colours(const Image& im) {
  std::set<std::uint32_t> c;
  for (int y = 0; y < im.height; y += 2)
    for (int x = 0; x < im.width; x += 2) {
      const Rgb p = im.get(x, y);
      c.insert(std::uint32_t(p[0]) << 16 | std::uint32_t(p[1]) << 8 | p[2]);
    }
  return c.size();
}

void expectSummaryFields(const nlohmann::json& run, int steps) {
  EXPECT_EQ(run.at("steps").get<int>(), steps);
  for (const char* profile : {"stepTimeMeanMs", "stepTimeMaxMs"})
    for (const char* stage : {"commands", "rigidStep", "gather", "particleStep", "writeBack",
                              "policies", "report", "total"})
      EXPECT_GE(run.at(profile).at(stage).get<double>(), 0.0) << profile << "." << stage;
  // Whole-step percentiles: ordered, and the largest is the largest total of the profile.
  const nlohmann::json& st = run.at("stepTimeMs");
  EXPECT_GT(st.at("p50").get<double>(), 0.0);
  EXPECT_LE(st.at("p50").get<double>(), st.at("p99").get<double>());
  EXPECT_LE(st.at("p99").get<double>(), st.at("max").get<double>());
  EXPECT_EQ(st.at("max").get<double>(), run.at("stepTimeMaxMs").at("total").get<double>());
  const nlohmann::json& cpu = run.at("stepCpuMs");
  EXPECT_GE(cpu.at("p50").get<double>(), 0.0);
  EXPECT_LE(cpu.at("p50").get<double>(), cpu.at("p99").get<double>());
  EXPECT_LE(cpu.at("p99").get<double>(), cpu.at("max").get<double>());
  for (const char* f : {"initial", "final", "drift", "maxGain", "maxRise5", "maxRise5Fraction",
                        "maxRiseStep", "maxRiseFromStep", "scale"})
    EXPECT_TRUE(run.at("energy").contains(f)) << f;
  const nlohmann::json& e = run.at("energy");
  EXPECT_GE(e.at("maxRise5").get<double>(), 0.0);
  EXPECT_GE(e.at("scale").get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(e.at("maxRise5Fraction").get<double>(),
                   e.at("maxRise5").get<double>() / e.at("scale").get<double>());
  EXPECT_LE(e.at("maxRiseStep").get<int>(), steps);
  EXPECT_LE(e.at("maxRiseStep").get<int>() - e.at("maxRiseFromStep").get<int>(), kRiseWindow);
  for (const char* f : {"initial", "final", "drift", "angularDrift"})
    EXPECT_TRUE(run.at("momentum").contains(f)) << f;
  EXPECT_GE(run.at("maxPenetration").get<double>(), 0.0);
  for (const char* f : {"total", "toParticles", "toRigid"})
    EXPECT_TRUE(run.at("switches").contains(f)) << f;
  for (const char* f : {"initial", "final", "max"})
    EXPECT_TRUE(run.at("particlesAlive").contains(f)) << f;
  for (const char* f :
       {"conversions", "maxLinearMomentum", "maxAngularMomentum", "maxEnergyGain", "energyGained"})
    EXPECT_TRUE(run.at("conversionErrors").contains(f)) << f;
  EXPECT_TRUE(run.contains("fractures"));
}

TEST(Comparison, ShortRunWritesEveryFileWithTheExpectedColumnsAndFields) {
  const scenes::Scene scene = scenes::loadBundledScene("drop");
  CompareOptions o;
  o.seconds = 0.8;  // past the impact: the hybrid run switches
  o.frameCount = 3;
  o.tileWidth = 160;
  o.tileHeight = 120;
  int calls = 0;
  o.progress = [&](int, int, int) { ++calls; };
  const Comparison c = runComparison(scene, o);
  ASSERT_EQ(c.runs.size(), 3u);
  EXPECT_EQ(calls, 3 * c.steps);
  EXPECT_TRUE(c.renderNote.empty()) << c.renderNote;

  const auto dir = freshDir("drop");
  const auto files = writeReport(c, dir);
  for (const char* f :
       {"summary.json", "timeline.csv", "energy.png", "momentum.png", "step_time.png",
        "particles.png", "frame_0.png", "frame_1.png", "frame_2.png"}) {
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / f)) << f;
    EXPECT_NE(std::find(files.begin(), files.end(), dir / f), files.end()) << f;
  }

  // summary.json: every run with every field.
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir / "summary.json"));
  EXPECT_EQ(summary.at("scene"), "drop");
  EXPECT_EQ(summary.at("steps").get<int>(), c.steps);
  for (const char* run : {"rigid", "particles", "hybrid"}) {
    SCOPED_TRACE(run);
    expectSummaryFields(summary.at("runs").at(run), c.steps);
  }
  EXPECT_GE(summary["runs"]["hybrid"]["switches"]["toParticles"].get<int>(), 1) << "impact policy";
  EXPECT_EQ(summary["runs"]["rigid"]["particlesAlive"]["max"].get<int>(), 0);
  EXPECT_GT(summary["runs"]["particles"]["particlesAlive"]["max"].get<int>(), 0);

  // timeline.csv: the header, then one row per step and run, each with every column.
  std::ifstream csv(dir / "timeline.csv");
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(split(line), timelineColumns());
  int rows = 0;
  std::set<std::string> runs;
  while (std::getline(csv, line)) {
    const auto fields = split(line);
    ASSERT_EQ(fields.size(), timelineColumns().size()) << line;
    runs.insert(fields[0]);
    ++rows;
  }
  EXPECT_EQ(rows, 3 * c.steps);
  EXPECT_EQ(runs, (std::set<std::string>{"rigid", "particles", "hybrid"}));

  // Plots and frames are PNGs with content.
  for (const char* f : {"energy.png", "momentum.png", "step_time.png", "particles.png"}) {
    const Image im = readPng(dir / f);
    EXPECT_EQ(im.width, 900) << f;
    EXPECT_GT(colours(im), 4u) << f;
  }
  // Each tile shows the box: warm pixels (red well above blue), which neither the grey ground
  // nor the blue sky has, below the label strip.
  const Image frame = readPng(dir / "frame_1.png");
  EXPECT_EQ(frame.width, 3 * 160 + 2 * 4);
  EXPECT_EQ(frame.height, 120 + legend(frame.width, 1.0).height) << "tiles, then the legend";
  for (int tile = 0; tile < 3; ++tile) {
    int warm = 0;
    for (int y = 26; y < 120; ++y)
      for (int x = 0; x < 160; ++x) {
        const Rgb p = frame.get(tile * 164 + x, y);
        warm += int(p[0]) - int(p[2]) > 40;
      }
    EXPECT_GT(warm, 20) << "tile " << tile << " does not show the box";
  }
}

// The hybrid wall's pattern: E drops, then rises by far more than it ever exceeds E(0).
TEST(EnergyMetrics, ARiseAfterADipIsReportedWhereMaxGainHidesIt) {
  RunResult r;
  r.initial.kinetic = 1017.0;
  r.energyScale = 1017.0;
  const double e[] = {1000.0, 900.0, 800.0, 707.0, 831.0, 1031.0, 1020.0, 1010.0};
  for (std::size_t k = 0; k < std::size(e); ++k) {
    StepSample s;
    s.step = k + 1;
    s.measures.kinetic = e[k];
    r.timeline.push_back(s);
  }
  // Exact: sums of a few doubles of this size are exact to 1e-12 J.
  EXPECT_NEAR(r.maxEnergyGain(), 1031.0 - 1017.0, 1e-9);
  const Rise rise = r.maxRise5();
  EXPECT_NEAR(rise.rise, 1031.0 - 707.0, 1e-9);
  EXPECT_EQ(rise.from, 4u);  // step 4 (E index 0 is before the first step)
  EXPECT_EQ(rise.to, 6u);
}

TEST(EnergyMetrics, TheWindowBoundsTheRiseAndAFallingSeriesHasNone) {
  // A slow climb of 1 J per step: within 5 steps it rises 5 J, whatever its length.
  std::vector<double> climb;
  for (int k = 0; k < 40; ++k) climb.push_back(double(k));
  EXPECT_NEAR(maxRise(climb, 5).rise, 5.0, 1e-12);
  EXPECT_NEAR(maxRise(climb, 1).rise, 1.0, 1e-12);
  EXPECT_EQ(maxRise(climb, 5).from, 0u);  // ties: the earliest
  EXPECT_EQ(maxRise(climb, 5).to, 5u);
  // A rise spread over 6 steps is not seen whole by a 5-step window.
  const std::vector<double> wide = {0, 0, 0, 1, 2, 3, 4, 5, 6, 6};
  EXPECT_NEAR(maxRise(wide, 5).rise, 5.0, 1e-12);
  EXPECT_NEAR(maxRise(wide, 6).rise, 6.0, 1e-12);
  const std::vector<double> falling = {5, 4, 3, 2};
  EXPECT_EQ(maxRise(falling, 5).rise, 0.0);
  EXPECT_EQ(maxRise(falling, 5).to, 0u);
  EXPECT_THROW(maxRise(falling, 0), Error);
}

TEST(EnergyMetrics, TheScaleIsKineticPlusPotentialAboveTheFloor) {
  // drop: one body falling onto the ground plane at y = 0, at rest at first.
  const scenes::Scene scene = scenes::loadBundledScene("drop");
  const scenes::SceneWorld w(scene, Mode::Rigid);
  double expected = w.measure().kinetic;
  const float g = w.world().settings().gravity.norm();
  for (BodyId id : w.world().bodies())
    expected += double(w.world().mass(id)) * g * w.world().centerOfMass(id).y();
  // float positions and masses: relative 1e-5.
  EXPECT_NEAR(energyScale(w), expected, 1e-5 * expected);
}

TEST(Comparison, WithoutRenderingTheRunsStillWriteTheirFiles) {
  CompareOptions o;
  o.seconds = 0.1;
  o.render = false;
  const Comparison c = runComparison(scenes::loadBundledScene("wall"), o);
  EXPECT_FALSE(c.renderNote.empty());
  const auto dir = freshDir("wall");
  writeReport(c, dir);
  EXPECT_TRUE(std::filesystem::exists(dir / "summary.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "frame_0.png"));
}

TEST(Comparison, PlotDrawsEachSeriesInItsColour) {
  PlotSpec spec;
  spec.title = "test";
  spec.series.push_back({"up", {255, 0, 0}, {0, 1, 2}, {0, 1, 2}});
  spec.series.push_back({"down", {0, 0, 255}, {0, 1, 2}, {2, 1, 0}});
  const Image im = drawPlot(spec);
  int red = 0, blue = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const Rgb p = im.get(x, y);
      red += p == Rgb{255, 0, 0};
      blue += p == Rgb{0, 0, 255};
    }
  EXPECT_GT(red, 500);
  EXPECT_GT(blue, 500);
}

int run(const std::string& args, const std::filesystem::path& log) {
  const std::string cmd =
      std::string(CHIMERA_DEMO_EXE) + " " + args + " > " + log.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string read(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ChimeraDemo, CompareWritesTheFilesAndPrintsPlainLinesWhenNotATerminal) {
  const auto dir = freshDir("cli");
  std::filesystem::create_directories(dir);
  const auto log = dir / "log.txt";
  ASSERT_EQ(
      run("compare --scene drop --seconds 0.25 --frames 2 --out " + (dir / "out").string(), log), 0)
      << read(log);
  const std::string out = read(log);
  EXPECT_EQ(out.find('\r'), std::string::npos) << "no progress bar into a file";
  for (const char* s : {"rigid", "particles", "hybrid", "steps done", "wrote", "summary.json"})
    EXPECT_NE(out.find(s), std::string::npos) << s << "\n" << out;
  for (const char* f : {"summary.json", "timeline.csv", "energy.png", "frame_0.png", "frame_1.png"})
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / f)) << f;
}

TEST(ChimeraDemo, BadUsageAndUnknownScenesAreRefused) {
  const auto dir = freshDir("cli_bad");
  std::filesystem::create_directories(dir);
  const auto log = dir / "log.txt";
  EXPECT_EQ(run("compare", log), 2);
  EXPECT_NE(read(log).find("--scene"), std::string::npos);
  EXPECT_EQ(run("compare --scene drop --seconds -1", log), 2);
  EXPECT_EQ(run("frobnicate", log), 2);
  EXPECT_EQ(run("compare --scene nosuchscene --out " + (dir / "x").string(), log), 1);
  EXPECT_NE(read(log).find("no such scene"), std::string::npos) << read(log);
  EXPECT_FALSE(std::filesystem::exists(dir / "x"));
}

}  // namespace
}  // namespace chimera::compare
