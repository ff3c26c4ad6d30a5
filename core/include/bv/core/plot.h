#pragma once
// Pictures with axes, units, tick labels and colour bars, drawn by gnuplot (Debian's gnuplot-nox;
// scripts/install-deps.sh installs it): every plot the project writes goes through here.
//
//   bv::plot::Figure f(1000, 600);
//   const std::string img = f.floatArray(values, cols, rows);   // a binary array for the script
//   f << "set xlabel 'time (ms)'\n" << "plot " << img << " dx=0.5 dy=0.1 with image\n";
//   f.writePng("out/spectrogram.png");                           // atomic
//
// The script and its data files live in a private folder beside the output (nothing is written
// elsewhere), removed when gnuplot is done. Failures are IoErrors carrying gnuplot's message.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace bv::plot {

class Figure {
 public:
  Figure(int widthPixels, int heightPixels);

  // A row-major float matrix (`rows` x `cols`, row 0 at the bottom: the lowest y) as a gnuplot
  // data source: "'<file>' binary array=(cols,rows) format='%float'". Non-finite values are drawn
  // as nothing (holes).
  std::string floatArray(const std::vector<float>& values, int cols, int rows);
  // RGB bytes, row-major with row 0 at the top (as images are stored): for "with rgbimage".
  std::string rgbArray(const std::vector<std::uint8_t>& rgb, int cols, int rows);

  Figure& operator<<(const std::string& text);

  // Renders to a PNG (pngcairo), written atomically.
  void writePng(const std::string& path) const;
  // Renders to SVG text (for embedding in a page); the work folder is made inside `workDir`.
  std::string svg(const std::string& workDir) const;

 private:
  void render(const std::string& terminal, const std::string& workBase, const std::string& extension,
              const std::string& finalPath, std::string* text) const;
  int width_, height_;
  std::string script_;
  struct Blob {
    std::string name;
    std::string bytes;
  };
  std::vector<Blob> blobs_;
};

// "$name << EOD\n" rows of whitespace-separated numbers "EOD\n" (non-finite values as NaN).
std::string dataBlock(const std::string& name, const std::vector<std::vector<double>>& rows);
// A number as gnuplot reads it ("%.6g"; NaN for non-finite).
std::string number(double v);
// Text quoted for a gnuplot single-quoted string.
std::string quoted(const std::string& text);
// The palette lines of a perceptually ordered dark-to-bright map (magma-like).
inline constexpr const char* kMagmaPalette =
    "set palette defined (0 '#000004', 1 '#50127b', 2 '#b73779', 3 '#fc8961', 4 '#fcfdbf')\n";
// The one depth palette of every picture (gnuplot's and the drawn ones): matplotlib's viridis
// reversed, near yellow, far purple. depthColour takes depth / range in [0, 1] (clamped; not
// finite: near); depthPalette is the same map as gnuplot's palette lines, over cbrange.
std::array<std::uint8_t, 3> depthColour(double t);
std::string depthPalette();

}  // namespace bv::plot
