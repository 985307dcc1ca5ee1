// The files of a comparison. summary.json holds per run: steps, mean and max ms per stage,
// energy and momentum drift, max penetration, switches, particles, conversion errors.
#include "report_files.h"

#include "plot.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>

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

}  // namespace

const std::vector<std::string>& timelineColumns() {
  static const std::vector<std::string> columns = {"run",
                                                   "step",
                                                   "time",
                                                   "kinetic",
                                                   "potential",
                                                   "energy",
                                                   "px",
                                                   "py",
                                                   "pz",
                                                   "lx",
                                                   "ly",
                                                   "lz",
                                                   "penetration",
                                                   "particles",
                                                   "bodies",
                                                   "rigid_bodies",
                                                   "particle_bodies",
                                                   "switches",
                                                   "fractures",
                                                   "ms_commands",
                                                   "ms_rigid_step",
                                                   "ms_gather",
                                                   "ms_particle_step",
                                                   "ms_write_back",
                                                   "ms_policies",
                                                   "ms_report",
                                                   "ms_total"};
  return columns;
}

std::vector<std::filesystem::path> writeReport(const Comparison& c,
                                               const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error(dir.string() + ": cannot create the folder (" + ec.message() + ")");
  std::vector<std::filesystem::path> files;

  // summary.json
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
    ordered_json j;
    j["steps"] = r.timeline.size();
    j["wallSeconds"] = r.wallSeconds;
    j["stepTimeMeanMs"] = profileJson(r.meanProfile);
    j["stepTimeMaxMs"] = profileJson(r.maxProfile);
    j["energy"] = {{"initial", r.initial.energy()},
                   {"final", last.energy()},
                   {"drift", r.energyDrift()},
                   {"maxGain", r.maxEnergyGain()}};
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
  files.push_back(dir / "summary.json");
  writeText(files.back(), summary.dump(2) + "\n");

  // timeline.csv
  {
    std::string csv;
    for (std::size_t i = 0; i < timelineColumns().size(); ++i)
      csv += (i ? "," : "") + timelineColumns()[i];
    csv += "\n";
    char row[1024];
    for (const RunResult& r : c.runs)
      for (const StepSample& s : r.timeline) {
        const Measures& m = s.measures;
        const StepProfile& p = s.profile;
        std::snprintf(
            row, sizeof row,
            "%s,%llu,%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.6g,%u,%d,%d,%d,%d,%d,"
            "%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n",
            scenes::toString(r.mode), static_cast<unsigned long long>(s.step), s.time, m.kinetic,
            m.potential, m.energy(), m.momentum.x(), m.momentum.y(), m.momentum.z(),
            m.angularMomentum.x(), m.angularMomentum.y(), m.angularMomentum.z(), m.penetration,
            m.particles, m.bodies, m.rigidBodies, m.particleBodies, s.switches, s.fractures,
            p.commands, p.rigidStep, p.gather, p.particleStep, p.writeBack, p.policies, p.report,
            p.total);
        csv += row;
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
       [](const StepSample& s) { return s.profile.total; }},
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

  // Frames: the runs side by side at each instant.
  for (std::size_t k = 0; k < c.frameTimes.size(); ++k) {
    bool all = !c.runs.empty();
    for (const RunResult& r : c.runs) all = all && k < r.frames.size();
    if (!all) break;
    const int tw = c.runs[0].frames[k].width, th = c.runs[0].frames[k].height, gap = 4;
    Image frame(int(c.runs.size()) * tw + (int(c.runs.size()) - 1) * gap, th, {40, 40, 40});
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
