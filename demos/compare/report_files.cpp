// The files of a comparison. summary.json holds per run: steps, mean and max ms per stage,
// p50 / p99 / max of the whole step's ms,
// energy (drift, max gain over E(0), largest rise within 5 steps, scale) and momentum drift,
// max penetration, switches, particles, conversion errors.
#include "report_files.h"

#include "draw_list.h"
#include "plot.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

namespace chimera::compare {
namespace {

using nlohmann::ordered_json;

const Rgb kRunColors[3] = {{200, 60, 40}, {40, 110, 200}, {40, 160, 70}};

ordered_json profileJson(const StepProfile& p) {
  return ordered_json{{"commands", p.commands},   {"rigidStep", p.rigidStep},
                      {"gather", p.gather},       {"particleStep", p.particleStep},
                      {"writeBack", p.writeBack}, {"policies", p.policies},
                      {"report", p.report},       {"total", p.total}};
}

ordered_json vec(const Eigen::Vector3d& v) {
  return ordered_json::array({v.x(), v.y(), v.z()});
}

void writeText(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
  if (!out) throw Error(file.string() + ": cannot be written");
}

Series series(const RunResult& r, int index, double (*value)(const StepSample&)) {
  Series s;
  s.label = scenes::toString(r.mode);
  s.color = kRunColors[index % 3];
  for (const StepSample& t : r.timeline) {
    s.x.push_back(t.time);
    s.y.push_back(value(t));
  }
  return s;
}

// timeline.csv after its "run" column: one line per column (name, printf format of a double,
// value). A new field of HybridStepReport (StepSample::report keeps the scalars) is one more line.
struct TimelineColumn {
  const char* name;
  const char* format;
  double (*value)(const StepSample&);
};
const TimelineColumn kTimeline[] = {
    {"step", "%.0f", [](const StepSample& s) { return double(s.step); }},
    {"time", "%.6f", [](const StepSample& s) { return s.time; }},
    {"kinetic", "%.9g", [](const StepSample& s) { return s.measures.kinetic; }},
    {"potential", "%.9g", [](const StepSample& s) { return s.measures.potential; }},
    {"energy", "%.9g", [](const StepSample& s) { return s.measures.energy(); }},
    {"px", "%.9g", [](const StepSample& s) { return s.measures.momentum.x(); }},
    {"py", "%.9g", [](const StepSample& s) { return s.measures.momentum.y(); }},
    {"pz", "%.9g", [](const StepSample& s) { return s.measures.momentum.z(); }},
    {"lx", "%.9g", [](const StepSample& s) { return s.measures.angularMomentum.x(); }},
    {"ly", "%.9g", [](const StepSample& s) { return s.measures.angularMomentum.y(); }},
    {"lz", "%.9g", [](const StepSample& s) { return s.measures.angularMomentum.z(); }},
    {"penetration", "%.6g", [](const StepSample& s) { return s.measures.penetration; }},
    {"particles", "%.0f", [](const StepSample& s) { return double(s.measures.particles); }},
    {"bodies", "%.0f", [](const StepSample& s) { return double(s.measures.bodies); }},
    {"rigid_bodies", "%.0f", [](const StepSample& s) { return double(s.measures.rigidBodies); }},
    {"particle_bodies", "%.0f",
     [](const StepSample& s) { return double(s.measures.particleBodies); }},
    {"switches", "%.0f", [](const StepSample& s) { return double(s.switches); }},
    {"fractures", "%.0f", [](const StepSample& s) { return double(s.fractures); }},
    {"ledger_external", "%.9g", [](const StepSample& s) { return s.report.energy.external; }},
    {"ledger_commands", "%.9g", [](const StepSample& s) { return s.report.energy.commands; }},
    {"ledger_rigid_step", "%.9g", [](const StepSample& s) { return s.report.energy.rigidStep; }},
    {"ledger_particle_step", "%.9g",
     [](const StepSample& s) { return s.report.energy.particleStep; }},
    {"ledger_write_back", "%.9g", [](const StepSample& s) { return s.report.energy.writeBack; }},
    {"ledger_total", "%.9g", [](const StepSample& s) { return s.report.energy.end; }},
    {"ms_commands", "%.6f", [](const StepSample& s) { return s.report.profile.commands; }},
    {"ms_rigid_step", "%.6f", [](const StepSample& s) { return s.report.profile.rigidStep; }},
    {"ms_gather", "%.6f", [](const StepSample& s) { return s.report.profile.gather; }},
    {"ms_particle_step", "%.6f", [](const StepSample& s) { return s.report.profile.particleStep; }},
    {"ms_write_back", "%.6f", [](const StepSample& s) { return s.report.profile.writeBack; }},
    {"ms_policies", "%.6f", [](const StepSample& s) { return s.report.profile.policies; }},
    {"ms_report", "%.6f", [](const StepSample& s) { return s.report.profile.report; }},
    {"ms_total", "%.6f", [](const StepSample& s) { return s.report.profile.total; }},
    {"cpu_ms", "%.6f", [](const StepSample& s) { return s.cpuMs; }},
    {"deferred_fractures", "%.0f",
     [](const StepSample& s) { return double(s.report.deferredFractures); }},
    {"deferred_switches", "%.0f",
     [](const StepSample& s) { return double(s.report.deferredSwitches); }},
    {"debris_particles", "%.0f",
     [](const StepSample& s) { return double(s.report.debris.liveParticles); }},
};

}  // namespace

const std::vector<std::string>& timelineColumns() {
  static const std::vector<std::string> columns = [] {
    std::vector<std::string> c = {"run"};
    for (const TimelineColumn& col : kTimeline) c.push_back(col.name);
    return c;
  }();
  return columns;
}

double timelineValue(std::size_t column, const StepSample& s) {
  if (column < 1 || column > std::size(kTimeline))
    throw Error("timelineValue: column = " + std::to_string(column) + " must be in [1, " +
                std::to_string(std::size(kTimeline)) + "] (0 is the run's name)");
  return kTimeline[column - 1].value(s);
}

std::string summaryJson(const Comparison& c) {
  ordered_json summary;
  summary["scene"] = c.scene.name;
  summary["description"] = c.scene.description;
  summary["source"] = c.scene.source;
  summary["seconds"] = c.seconds;
  summary["dt"] = c.scene.settings.fixedDt;
  summary["steps"] = c.steps;
  summary["frameTimes"] = c.frameTimes;
  if (!c.renderNote.empty()) summary["renderNote"] = c.renderNote;
  ordered_json runs = ordered_json::object();
  for (const RunResult& r : c.runs) {
    const Measures& last = r.timeline.empty() ? r.initial : r.timeline.back().measures;
    const Rise rise = r.maxRise5();
    ordered_json j;
    j["steps"] = r.timeline.size();
    j["wallSeconds"] = r.wallSeconds;
    j["stepTimeMeanMs"] = profileJson(r.meanProfile);
    j["stepTimeMaxMs"] = profileJson(r.maxProfile);
    j["stepTimeMs"] = {{"p50", r.stepP50Ms}, {"p99", r.stepP99Ms}, {"max", r.stepMaxMs}};
    j["stepCpuMs"] = {{"p50", r.cpuP50Ms}, {"p99", r.cpuP99Ms}, {"max", r.cpuMaxMs}};
    j["energy"] = {{"initial", r.initial.energy()}, {"final", last.energy()},
                   {"drift", r.energyDrift()},      {"maxGain", r.maxEnergyGain()},
                   {"maxRise5", rise.rise},         {"maxRise5Fraction", rise.rise / r.energyScale},
                   {"maxRiseStep", rise.to},        {"maxRiseFromStep", rise.from},
                   {"scale", r.energyScale}};
    // The ledger's totals per stage over the run (J): where the energy went.
    EnergyLedger sum;
    double largest = 0.0;
    std::string largestAt;
    for (const StepSample& t : r.timeline) {
      const EnergyLedger& e = t.report.energy;
      sum.external += e.external;
      sum.commands += e.commands;
      sum.rigidStep += e.rigidStep;
      sum.particleStep += e.particleStep;
      sum.writeBack += e.writeBack;
      if (e.largestRise > largest) {
        largest = e.largestRise;
        largestAt = std::string(e.largestRiseStage) + " at step " + std::to_string(t.step);
      }
    }
    j["ledger"] = {{"external", sum.external},   {"commands", sum.commands},
                   {"rigidStep", sum.rigidStep}, {"particleStep", sum.particleStep},
                   {"writeBack", sum.writeBack}, {"coupling", sum.particleStep + sum.writeBack},
                   {"largestBodyRise", largest}, {"largestBodyRiseAt", largestAt}};
    j["momentum"] = {{"initial", vec(r.initial.momentum)},
                     {"final", vec(last.momentum)},
                     {"drift", r.momentumDrift()},
                     {"angularInitial", vec(r.initial.angularMomentum)},
                     {"angularFinal", vec(last.angularMomentum)},
                     {"angularDrift", r.angularMomentumDrift()}};
    j["maxPenetration"] = r.maxPenetration;
    j["switches"] = {{"total", r.switches}, {"toParticles", r.toParticles}, {"toRigid", r.toRigid}};
    j["fractures"] = r.fractures;
    j["fragments"] = r.fragments;
    j["quarantined"] = r.quarantined;
    j["particlesAlive"] = {
        {"initial", r.initial.particles}, {"final", last.particles}, {"max", r.maxParticles}};
    j["bodies"] = {{"initial", r.initial.bodies},
                   {"final", last.bodies},
                   {"finalRigid", last.rigidBodies},
                   {"finalParticles", last.particleBodies}};
    j["conversionErrors"] = {{"conversions", r.conversion.conversions},
                             {"maxLinearMomentum", r.conversion.maxLinearMomentum},
                             {"maxAngularMomentum", r.conversion.maxAngularMomentum},
                             {"maxEnergyGain", r.conversion.maxEnergyGain},
                             {"energyGained", r.conversion.energyGained},
                             {"deformationEnergy", r.conversion.deformationEnergy}};
    runs[scenes::toString(r.mode)] = j;
  }
  summary["runs"] = runs;
  return summary.dump(2) + "\n";
}

std::vector<std::filesystem::path> writeReport(const Comparison& c,
                                               const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error(dir.string() + ": cannot create the folder (" + ec.message() + ")");
  std::vector<std::filesystem::path> files;

  files.push_back(dir / "summary.json");
  writeText(files.back(), summaryJson(c));

  // timeline.csv
  {
    std::string csv;
    for (std::size_t i = 0; i < timelineColumns().size(); ++i)
      csv += (i ? "," : "") + timelineColumns()[i];
    csv += "\n";
    char cell[64];
    for (const RunResult& r : c.runs)
      for (const StepSample& s : r.timeline) {
        csv += scenes::toString(r.mode);
        for (const TimelineColumn& col : kTimeline) {
          std::snprintf(cell, sizeof cell, col.format, col.value(s));
          (csv += ',') += cell;
        }
        csv += '\n';
      }
    files.push_back(dir / "timeline.csv");
    writeText(files.back(), csv);
  }

  // Plots.
  struct PlotDef {
    const char* file;
    const char* title;
    const char* yLabel;
    double (*value)(const StepSample&);
  };
  const PlotDef plots[] = {
      {"energy.png", "total energy (kinetic + potential)", "J",
       [](const StepSample& s) { return s.measures.energy(); }},
      {"momentum.png", "linear momentum |p|", "kg m/s",
       [](const StepSample& s) { return s.measures.momentum.norm(); }},
      {"step_time.png", "step time (all stages)", "ms",
       [](const StepSample& s) { return s.report.profile.total; }},
      {"particles.png", "live particles", "count",
       [](const StepSample& s) { return double(s.measures.particles); }},
  };
  for (const PlotDef& d : plots) {
    PlotSpec spec;
    spec.title = c.scene.name + ": " + d.title;
    spec.xLabel = "time (s)";
    spec.yLabel = d.yLabel;
    for (std::size_t i = 0; i < c.runs.size(); ++i)
      spec.series.push_back(series(c.runs[i], int(i), d.value));
    files.push_back(dir / d.file);
    writePng(drawPlot(spec), files.back());
  }

  // The energy ledger of each run: the cumulative change booked to each stage.
  {
    struct Stage {
      const char* name;
      double EnergyLedger::*field;
      Rgb color;
    };
    const Stage stages[] = {{"commands", &EnergyLedger::commands, {200, 60, 60}},
                            {"rigid step", &EnergyLedger::rigidStep, {40, 90, 200}},
                            {"particle step", &EnergyLedger::particleStep, {40, 160, 60}},
                            {"write-back", &EnergyLedger::writeBack, {200, 140, 0}},
                            {"external", &EnergyLedger::external, {120, 120, 120}}};
    for (const RunResult& r : c.runs) {
      PlotSpec spec;
      spec.title = c.scene.name + " (" + scenes::toString(r.mode) +
                   "): energy ledger, cumulative change per stage";
      spec.xLabel = "time (s)";
      spec.yLabel = "J";
      for (const Stage& st : stages) {
        Series s;
        s.label = st.name;
        s.color = st.color;
        double acc = 0.0;
        for (const StepSample& t : r.timeline) {
          acc += t.report.energy.*st.field;
          s.x.push_back(t.time);
          s.y.push_back(acc);
        }
        spec.series.push_back(std::move(s));
      }
      files.push_back(dir / (std::string("ledger_") + scenes::toString(r.mode) + ".png"));
      writePng(drawPlot(spec), files.back());
    }
  }

  // Frames: the runs side by side at each instant.
  for (std::size_t k = 0; k < c.frameTimes.size(); ++k) {
    bool all = !c.runs.empty();
    for (const RunResult& r : c.runs) all = all && k < r.frames.size();
    if (!all) break;
    const int tw = c.runs[0].frames[k].width, th = c.runs[0].frames[k].height, gap = 4;
    const int fw = int(c.runs.size()) * tw + (int(c.runs.size()) - 1) * gap;
    const Image key = legend(fw, double(c.markSteps) * double(c.scene.settings.fixedDt));
    Image frame(fw, th + key.height, {40, 40, 40});
    frame.blit(key, 0, th);
    for (std::size_t i = 0; i < c.runs.size(); ++i) {
      const int x = int(i) * (tw + gap);
      frame.blit(c.runs[i].frames[k], x, 0);
      char label[96];
      std::snprintf(label, sizeof label, "%s  t=%.2fs", scenes::toString(c.runs[i].mode),
                    c.frameTimes[k]);
      frame.fillRect(x, 0, x + textWidth(label, 2) + 12, textHeight(2) + 12, {255, 255, 255});
      frame.text(x + 6, 6, label, kRunColors[i % 3], 2);
    }
    char name[32];
    std::snprintf(name, sizeof name, "frame_%zu.png", k);
    files.push_back(dir / name);
    writePng(frame, files.back());
  }
  return files;
}

}  // namespace chimera::compare
