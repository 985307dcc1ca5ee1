// chimera-viewer in a real window under Xvfb: a few frames, a screenshot, and every view in it
// shows a scene (not blank); the debug-draw overlay draws over every view. Skipped when
// xvfb-run is not installed.
#include "image.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace chimera::compare {
namespace {

std::size_t colours(const Image& im, int x0, int x1) {
  std::set<std::uint32_t> c;
  for (int y = 0; y < im.height; y += 2)
    for (int x = x0; x < x1; x += 2) {
      const Rgb p = im.get(x, y);
      c.insert(std::uint32_t(p[0]) << 16 | std::uint32_t(p[1]) << 8 | p[2]);
    }
  return c.size();
}

TEST(ChimeraViewer, ShowsTheThreeRunsInAWindowUnderXvfb) {
  if (std::system("command -v xvfb-run > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "xvfb-run is not installed";
  const auto dir = std::filesystem::temp_directory_path() / "chimera_demos_tests" / "viewer";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto shot = dir / "screenshot.png", log = dir / "log.txt";
  // Under CHIMERA_SANITIZE the viewer still runs under ASan, but without leak checking: Mesa's
  // GLX driver is unloaded before exit and LeakSanitizer can neither attribute nor suppress
  // what it kept. ASAN_OPTIONS is read by sanitized programs only.
  const std::string cmd =
      "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 xvfb-run -a -s '-screen 0 1600x900x24' " +
      std::string(CHIMERA_VIEWER_EXE) + " --scene wall --frames 30 --screenshot " + shot.string() +
      " > " + log.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "see " << log;
  const Image im = readPng(shot);
  ASSERT_GT(im.width, 600);
  ASSERT_GT(im.height, 300);
  // The panel on the left, then rigid | particles | hybrid.
  const int x0 = 340, w = (im.width - x0) / 3;
  EXPECT_GT(colours(im, 0, x0), 8u) << "panel";
  for (int i = 0; i < 3; ++i)
    EXPECT_GT(colours(im, x0 + i * w, x0 + (i + 1) * w - 4), 20u) << "view " << i;
}

// --debug-draw: the overlay (HybridWorld::debugDraw through ImGui) draws over the three views.
// The viewer steps once per frame, so the same 30 frames without it are the same picture: the
// overlay is what differs, in every view (thousands of pixels: shapes, particle circles, bounds
// and contacts of a whole wall).
TEST(ChimeraViewer, DebugDrawOverlayDrawsOverEveryView) {
  if (std::system("command -v xvfb-run > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "xvfb-run is not installed";
  const auto dir = std::filesystem::temp_directory_path() / "chimera_demos_tests" / "overlay";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::vector<Image> shots;
  for (const char* extra : {"", " --debug-draw"}) {
    const auto shot = dir / (std::string("shot") + (extra[0] ? "_dd" : "") + ".png");
    const auto log = dir / "log.txt";
    const std::string cmd =
        "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 xvfb-run -a -s '-screen 0 1600x900x24' " +
        std::string(CHIMERA_VIEWER_EXE) + " --scene drop --frames 30 --screenshot " +
        shot.string() + extra + " > " + log.string() + " 2>&1";
    const int status = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "see " << log;
    shots.push_back(readPng(shot));
  }
  ASSERT_EQ(shots[0].width, shots[1].width);
  ASSERT_EQ(shots[0].height, shots[1].height);
  const int x0 = 340, w = (shots[0].width - x0) / 3;
  for (int i = 0; i < 3; ++i) {
    long differing = 0;
    for (int y = 0; y < shots[0].height; ++y)
      for (int x = x0 + i * w; x < x0 + (i + 1) * w - 4; ++x) {
        const std::size_t k = (std::size_t(y) * shots[0].width + x) * 3;
        differing += shots[0].pixels[k] != shots[1].pixels[k] ||
                     shots[0].pixels[k + 1] != shots[1].pixels[k + 1] ||
                     shots[0].pixels[k + 2] != shots[1].pixels[k + 2];
      }
    EXPECT_GT(differing, 500) << "view " << i;
  }
}

}  // namespace
}  // namespace chimera::compare
