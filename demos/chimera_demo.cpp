// chimera-demo: headless demos of Chimera.
//
//   chimera-demo compare --scene NAME [--seconds S] [--out DIR] [--frames N] [--no-render]
//       [--spheres]
//       Runs the scene all rigid, all particles and hybrid; prints a table; writes summary.json,
//       timeline.csv, plots and side-by-side frames to DIR (default out/NAME).
//   chimera-demo list
//       The bundled scenes, with their descriptions.
//
// Exit status: 0 on success, 1 when a scene or the output is refused, 2 on bad usage.
#include "report_files.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

using namespace chimera;

int usage(const char* why) {
  if (why) std::fprintf(stderr, "chimera-demo: %s\n", why);
  std::fprintf(stderr,
               "usage: chimera-demo compare --scene NAME [--seconds S] [--out DIR] [--frames N] "
               "[--no-render] [--spheres]\n"
               "       chimera-demo list\n");
  return 2;
}

int list() {
  for (const std::string& name : scenes::bundledSceneNames()) {
    try {
      const scenes::Scene s = scenes::loadBundledScene(name);
      std::printf("%-8s %s\n", name.c_str(), s.description.c_str());
    } catch (const Error& e) {
      std::printf("%-8s (invalid: %s)\n", name.c_str(), e.what());
    }
  }
  return 0;
}

int compareCommand(int argc, char** argv) {
  std::string scene, out;
  compare::CompareOptions options;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (a == "--scene") {
      const char* v = value();
      if (!v) return usage("--scene needs a name");
      scene = v;
    } else if (a == "--seconds") {
      const char* v = value();
      char* end = nullptr;
      options.seconds = v ? std::strtod(v, &end) : 0.0;
      if (!v || *end || !(options.seconds > 0.0) || options.seconds > 3600.0)
        return usage("--seconds needs a number in (0, 3600]");
    } else if (a == "--out") {
      const char* v = value();
      if (!v) return usage("--out needs a folder");
      out = v;
    } else if (a == "--frames") {
      const char* v = value();
      char* end = nullptr;
      const long n = v ? std::strtol(v, &end, 10) : 0;
      if (!v || *end || n < 2 || n > 100) return usage("--frames needs an integer in [2, 100]");
      options.frameCount = int(n);
    } else if (a == "--no-render") {
      options.render = false;
    } else if (a == "--spheres") {
      options.clusterSpheres = true;
    } else {
      return usage(("unknown argument " + a).c_str());
    }
  }
  if (scene.empty()) return usage("compare needs --scene NAME");
  const scenes::Scene s = scenes::loadBundledScene(scene);
  if (out.empty()) out = "out/" + s.name;

  // A progress bar on a terminal; one plain line per finished run otherwise (logs, pipes).
  const bool tty = isatty(STDOUT_FILENO) != 0;
  auto started = std::chrono::steady_clock::now();
  options.progress = [&](int run, int step, int steps) {
    const char* name = scenes::toString(scenes::kAllModes[std::size_t(run)]);
    if (step == 1) started = std::chrono::steady_clock::now();
    if (tty) {
      if (step % 4 != 0 && step != steps) return;
      const int width = 40, done = step * width / steps;
      std::printf("\r  %-10s [%.*s%*s] %3d%%", name, done,
                  "########################################", width - done, "", 100 * step / steps);
      if (step == steps) std::printf("\n");
      std::fflush(stdout);
    } else if (step == steps) {
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      std::printf("  %-10s %d steps done in %.2f s\n", name, steps, secs);
      std::fflush(stdout);
    }
  };
  std::printf("chimera-demo compare: scene %s (%s)\n", s.name.c_str(), s.source.c_str());
  const compare::Comparison c = compare::runComparison(s, options);
  std::printf("\n%s", compare::formatTable(c).c_str());
  if (!c.renderNote.empty()) std::printf("frames: not rendered (%s)\n", c.renderNote.c_str());
  const auto files = compare::writeReport(c, out);
  std::printf("\nwrote %zu files to %s:\n", files.size(), out.c_str());
  for (const auto& f : files) std::printf("  %s\n", f.string().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage("missing command");
  const std::string command = argv[1];
  try {
    if (command == "compare") return compareCommand(argc - 2, argv + 2);
    if (command == "list") return list();
    if (command == "--help" || command == "-h" || command == "help") return usage(nullptr), 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "chimera-demo: %s\n", e.what());
    return 1;
  }
  return usage(("unknown command " + command).c_str());
}
