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
    << "set multiplot layout 1,2\nplot $line using 1:2 with lines notitle\nplot " + img + " with image notitle\nunset multiplot\n";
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

}  // namespace
}  // namespace bv
