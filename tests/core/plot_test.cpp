// Pictures through gnuplot (plot.h): a PNG and an SVG come out with their axis labels, the work
// folder is gone afterwards, binary arrays reach the script, and a broken script is one IoError
// naming the picture and carrying gnuplot's message.
#include "bv/core/plot.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv {
namespace {

namespace fs = std::filesystem;

struct Dir {
  std::string path = (fs::temp_directory_path() / ("bv_plot_" + std::to_string(::getpid()))).string();
  Dir() { fs::create_directories(path); }
  ~Dir() { fs::remove_all(path); }
};

TEST(Plot, PngAndSvgWithAxesAndNothingLeftBehind) {
  Dir d;
  plot::Figure f(400, 300);
  const std::string img = f.floatArray({0, 1, 2, 3, 4, NAN}, 3, 2);
  f << plot::dataBlock("line", {{0, 1}, {1, 2.5}, {2, NAN}}) << "set xlabel 'time (ms)'\nset ylabel 'level (dB)'\n"
    << "set multiplot layout 1,2\nplot $line using 1:2 with lines notitle\nplot " + img +
           " with image notitle\nunset multiplot\n";
  f.writePng(d.path + "/a.png");
  const std::string png = readFile(d.path + "/a.png");
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  const std::string svg = f.svg(d.path);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("time (ms)"), std::string::npos);
  EXPECT_NE(svg.find("level (dB)"), std::string::npos);
  // Only the picture remains.
  int entries = 0;
  for (const auto& e : fs::directory_iterator(d.path)) {
    ++entries;
    EXPECT_EQ(e.path().filename(), "a.png");
  }
  EXPECT_EQ(entries, 1);
}

TEST(Plot, BrokenScriptIsOneIoErrorNamingThePicture) {
  Dir d;
  plot::Figure f(200, 100);
  f << "plot $nosuchblock using 1:2\n";
  try {
    f.writePng(d.path + "/b.png");
    FAIL() << "no error";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("b.png"), std::string::npos) << m;
    EXPECT_NE(m.find("gnuplot failed"), std::string::npos) << m;
  }
  EXPECT_FALSE(fileExists(d.path + "/b.png"));
}

TEST(Plot, NumbersAndQuotes) {
  EXPECT_EQ(plot::number(1.5), "1.5");
  EXPECT_EQ(plot::number(NAN), "NaN");
  EXPECT_EQ(plot::quoted("it's"), "'it''s'");
  EXPECT_EQ(plot::dataBlock("x", {{1, 2}}), "$x << EOD\n1 2\nEOD\n");
}

// One depth palette: near is viridis's yellow end, far its purple end, clamped outside [0, 1], and
// gnuplot's palette lines carry the same nine colours in the same order.
TEST(Plot, OneDepthPaletteNearYellowFarPurple) {
  using C = std::array<std::uint8_t, 3>;
  EXPECT_EQ(plot::depthColour(0.0), (C{253, 231, 37}));
  EXPECT_EQ(plot::depthColour(1.0), (C{68, 1, 84}));
  EXPECT_EQ(plot::depthColour(-3.0), plot::depthColour(0.0));
  EXPECT_EQ(plot::depthColour(7.0), plot::depthColour(1.0));
  EXPECT_EQ(plot::depthColour(NAN), plot::depthColour(0.0));
  EXPECT_EQ(plot::depthColour(0.5), (C{33, 144, 141}));
  // Darker with depth: the luma falls monotonically.
  auto luma = [](const C& c) { return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]; };
  for (int k = 1; k <= 64; ++k)
    EXPECT_LT(luma(plot::depthColour(k / 64.0)), luma(plot::depthColour((k - 1) / 64.0))) << k;
  const std::string p = plot::depthPalette();
  EXPECT_EQ(p.rfind("set palette defined (0 '#fde725', 1 ", 0), 0u) << p;
  EXPECT_NE(p.find(", 4 '#21908d', "), std::string::npos) << p;
  EXPECT_NE(p.find(", 8 '#440154')\n"), std::string::npos) << p;
}

}  // namespace
}  // namespace bv
