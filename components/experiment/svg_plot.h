#pragma once
/// @file
/// Line plots written as SVG, for the experiment's figures (Calandra
/// Figs. 4-8): a few series over a shared x axis, axes with ticks, a
/// legend. Plain text output, no dependency.
#include <string>
#include <vector>

namespace skinwbc::experiment {

struct PlotLine {
  std::string label;
  std::string color;  ///< any SVG colour, e.g. "#1f77b4"
  std::vector<double> x, y;  ///< same length; NaN points break the line
};

struct PlotSpec {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<PlotLine> lines;
  double width = 720, height = 420;
};

/// The SVG document of `spec`. Throws std::invalid_argument if a line's x
/// and y differ in length or no line has a finite point.
std::string render_svg(const PlotSpec& spec);
/// Writes render_svg(spec) to `path`; throws std::runtime_error naming the
/// file if it cannot be written.
void write_svg(const PlotSpec& spec, const std::string& path);

/// "Nice" tick values covering [lo, hi] (about `target` of them).
std::vector<double> nice_ticks(double lo, double hi, int target);

}  // namespace skinwbc::experiment
