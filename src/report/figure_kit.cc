#include "report/internal/figure_kit.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"

namespace metabeam::report::internal {

using nlohmann::json;

// A figure with its key and title; the caller adds the caption, traces and layout.
Figure NewFigure(std::string key, std::string title) {
  Figure f;
  f.key = std::move(key);
  f.title = std::move(title);
  return f;
}

namespace {
// Plotly's default palette (category10), so that colours match across figures.
constexpr const char* kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
}  // namespace

const char* Colour(size_t k) { return kPalette[k % std::size(kPalette)]; }

// Values rounded for the page: dB to 1e-3, which no plot resolves, keeps the page small.
double Round(double v, double step) { return std::round(v / step) * step; }

double Db(std::complex<double> z) { return 20.0 * std::log10(std::abs(z)); }

json DbArray(const Eigen::VectorXcd& z) {
  json a = json::array();
  for (Eigen::Index k = 0; k < z.size(); ++k) {
    const double v = Db(z(k));
    a.push_back(std::isfinite(v) ? json(Round(v, 1e-3)) : json(nullptr));
  }
  return a;
}

json Array(const Eigen::VectorXd& v, double step) {
  json a = json::array();
  for (Eigen::Index k = 0; k < v.size(); ++k) {
    if (!std::isfinite(v(k))) {
      a.push_back(nullptr);
    } else {
      a.push_back(step > 0.0 ? Round(v(k), step) : v(k));
    }
  }
  return a;
}

// Phase in degrees, unwrapped along the grid so that lines do not jump at ±180°.
json PhaseArray(const Eigen::VectorXcd& z) {
  json a = json::array();
  double previous = 0.0, offset = 0.0;
  for (Eigen::Index k = 0; k < z.size(); ++k) {
    const double p = std::arg(z(k)) * 180.0 / std::numbers::pi;
    if (k > 0) {
      const double d = p + offset - previous;
      if (d > 180.0) offset -= 360.0 * std::round(d / 360.0);
      if (d < -180.0) offset += 360.0 * std::round(-d / 360.0);
    }
    previous = p + offset;
    a.push_back(Round(previous, 1e-2));
  }
  return a;
}

json Line(const std::string& name, json y, const std::string& colour, const std::string& x,
          const std::string& dash, double width) {
  return json{{"type", "scatter"},
              {"mode", "lines"},
              {"name", name},
              {"x", x},
              {"y", std::move(y)},
              {"line", {{"color", colour}, {"width", width}, {"dash", dash}}},
              {"hovertemplate", "%{x:.4g} Hz<br>%{y:.2f}<extra>" + name + "</extra>"}};
}

json LogAxis(const std::string& title) {
  return json{{"type", "log"}, {"title", {{"text", title}}}, {"exponentformat", "power"}};
}

json LinearAxis(const std::string& title) { return json{{"title", {{"text", title}}}}; }

// The log-axis range (in decades) f_c/3 … 3 f_c, clipped to the grid: where a bandgap shows.
json RangeAround(double fc, const lti::FrequencyGrid& grid) {
  const Eigen::VectorXd f = grid.hz();
  const double lo = std::max(f(0), fc / 3.0), hi = std::min(f(f.size() - 1), 3.0 * fc);
  return json::array({std::log10(lo), std::log10(hi)});
}

std::string AxisName(const char* axis, int k) {
  return k == 1 ? std::string(axis) : fmt::format("{}{}", axis, k);
}

// x_n/x_e open loop on the analysis grid.
Eigen::VectorXcd OpenRatio(const Study& s) {
  return analysis::OpenLoopTransmissibility(s.loop_open, s.project.analysis.excitation - 1)
      .EndToEnd();
}

Eigen::VectorXd OpenRatioDb(const Study& s) {
  const Eigen::VectorXcd open = OpenRatio(s);
  Eigen::VectorXd v(open.size());
  for (Eigen::Index k = 0; k < open.size(); ++k) v(k) = Db(open(k));
  return v;
}

std::string RatioName(const Study& s) {
  return fmt::format("x{}/x{}", s.plant.num_cells(), s.project.analysis.excitation);
}

std::string Columns(const std::vector<std::string>& names,
                    const std::vector<const Eigen::VectorXd*>& columns) {
  std::string out;
  for (size_t c = 0; c < names.size(); ++c) out += (c ? "," : "") + names[c];
  out += "\n";
  const Eigen::Index rows = columns.empty() ? 0 : columns[0]->size();
  for (Eigen::Index r = 0; r < rows; ++r) {
    for (size_t c = 0; c < columns.size(); ++c) {
      const double v = (*columns[c])(r);
      out += c ? "," : "";
      out += std::isfinite(v) ? fmt::format("{:.17g}", v) : std::string("nan");
    }
    out += "\n";
  }
  return out;
}

Eigen::VectorXd DbOf(const Eigen::VectorXcd& z) {
  Eigen::VectorXd v(z.size());
  for (Eigen::Index k = 0; k < z.size(); ++k) v(k) = 20.0 * std::log10(std::abs(z(k)));
  return v;
}

io::MatArray Real(const std::string& name, const Eigen::MatrixXd& m) {
  io::MatArray a;
  a.name = name;
  a.dims = {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())};
  a.re.assign(m.data(), m.data() + m.size());
  return a;
}

io::MatArray Complex(const std::string& name, const Eigen::MatrixXcd& m) {
  io::MatArray a;
  a.name = name;
  a.dims = {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())};
  for (Eigen::Index k = 0; k < m.size(); ++k) {
    a.re.push_back(m.data()[k].real());
    a.im.push_back(m.data()[k].imag());
  }
  return a;
}

}  // namespace metabeam::report::internal
