#include "components/experiment/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace skinwbc::experiment {

namespace {

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

std::string tick_label(double v, double step) {
  char buf[32];
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < step * 1e-9 ? 0.0 : v);
  return buf;
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!(hi > lo)) hi = lo + 1.0;
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + step * 1e-9; t += step) {
    ticks.push_back(t);
  }
  return ticks;
}

std::string render_svg(const PlotSpec& spec) {
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin;
  double ymin = xmin, ymax = -xmin;
  for (const auto& l : spec.lines) {
    if (l.x.size() != l.y.size()) {
      throw std::invalid_argument("plot '" + spec.title + "': line '" + l.label + "' has " +
                                  std::to_string(l.x.size()) + " x values but " +
                                  std::to_string(l.y.size()) + " y values");
    }
    for (std::size_t i = 0; i < l.x.size(); ++i) {
      if (!std::isfinite(l.x[i]) || !std::isfinite(l.y[i])) continue;
      xmin = std::min(xmin, l.x[i]);
      xmax = std::max(xmax, l.x[i]);
      ymin = std::min(ymin, l.y[i]);
      ymax = std::max(ymax, l.y[i]);
    }
  }
  if (!std::isfinite(xmin)) {
    throw std::invalid_argument("plot '" + spec.title + "': no finite point to draw");
  }
  ymin = std::min(ymin, 0.0);  // magnitudes and errors: show the zero line
  if (ymax <= ymin) ymax = ymin + 1.0;
  ymax += 0.05 * (ymax - ymin);
  const auto xt = nice_ticks(xmin, xmax, 8);
  const auto yt = nice_ticks(ymin, ymax, 6);
  xmin = std::min(xmin, xt.front());
  xmax = std::max(xmax, xt.back());
  ymin = std::min(ymin, yt.front());
  ymax = std::max(ymax, yt.back());

  const double left = 70, right = 20, top = 40, bottom = 55;
  const double pw = spec.width - left - right, ph = spec.height - top - bottom;
  auto px = [&](double x) { return left + (x - xmin) / (xmax - xmin) * pw; };
  auto py = [&](double y) { return top + (1.0 - (y - ymin) / (ymax - ymin)) * ph; };

  std::string s;
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(spec.width) + "\" height=\"" +
       num(spec.height) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += "<text x=\"" + num(spec.width / 2) + "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">" +
       escape(spec.title) + "</text>\n";
  for (double t : xt) {
    s += "<line x1=\"" + num(px(t)) + "\" y1=\"" + num(top) + "\" x2=\"" + num(px(t)) + "\" y2=\"" +
         num(top + ph) + "\" stroke=\"#e0e0e0\"/>\n";
    s += "<text x=\"" + num(px(t)) + "\" y=\"" + num(top + ph + 16) +
         "\" text-anchor=\"middle\">" + tick_label(t, xt.size() > 1 ? xt[1] - xt[0] : 1.0) +
         "</text>\n";
  }
  for (double t : yt) {
    s += "<line x1=\"" + num(left) + "\" y1=\"" + num(py(t)) + "\" x2=\"" + num(left + pw) +
         "\" y2=\"" + num(py(t)) + "\" stroke=\"#e0e0e0\"/>\n";
    s += "<text x=\"" + num(left - 6) + "\" y=\"" + num(py(t) + 4) + "\" text-anchor=\"end\">" +
         tick_label(t, yt.size() > 1 ? yt[1] - yt[0] : 1.0) + "</text>\n";
  }
  s += "<rect x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(pw) + "\" height=\"" +
       num(ph) + "\" fill=\"none\" stroke=\"black\"/>\n";
  s += "<text x=\"" + num(left + pw / 2) + "\" y=\"" + num(spec.height - 12) +
       "\" text-anchor=\"middle\">" + escape(spec.x_label) + "</text>\n";
  s += "<text transform=\"translate(18," + num(top + ph / 2) +
       ") rotate(-90)\" text-anchor=\"middle\">" + escape(spec.y_label) + "</text>\n";
  for (const auto& l : spec.lines) {
    std::string d;
    bool pen = false;
    for (std::size_t i = 0; i < l.x.size(); ++i) {
      if (!std::isfinite(l.x[i]) || !std::isfinite(l.y[i])) {
        pen = false;
        continue;
      }
      d += (pen ? "L" : "M") + num(px(l.x[i])) + " " + num(py(l.y[i])) + " ";
      pen = true;
    }
    s += "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + escape(l.color) +
         "\" stroke-width=\"1.5\"/>\n";
  }
  double ly = top + 14;
  for (const auto& l : spec.lines) {
    s += "<line x1=\"" + num(left + pw - 150) + "\" y1=\"" + num(ly - 4) + "\" x2=\"" +
         num(left + pw - 125) + "\" y2=\"" + num(ly - 4) + "\" stroke=\"" + escape(l.color) +
         "\" stroke-width=\"2\"/>\n";
    s += "<text x=\"" + num(left + pw - 120) + "\" y=\"" + num(ly) + "\">" + escape(l.label) +
         "</text>\n";
    ly += 16;
  }
  s += "</svg>\n";
  return s;
}

void write_svg(const PlotSpec& spec, const std::string& path) {
  const std::string doc = render_svg(spec);
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write plot file '" + path + "'");
  f << doc;
  if (!f) throw std::runtime_error("cannot write plot file '" + path + "'");
}

}  // namespace skinwbc::experiment
