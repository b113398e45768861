#pragma once
// What the report's figures and files share: a new figure, the palette, rounded arrays for the
// page, lines and axes, the end-to-end ratio of a study, CSV columns and MAT-file arrays.

#include <Eigen/Dense>
#include <complex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "metabeam/io/mat_arrays.h"
#include "metabeam/report/report.h"

namespace metabeam::report::internal {

// A figure with its key and title; the caller adds the caption, traces and layout.
Figure NewFigure(std::string key, std::string title);

// A real or complex matrix as a MAT-file array of that name (column-major, as MATLAB's).
io::MatArray Real(const std::string& name, const Eigen::MatrixXd& m);
io::MatArray Complex(const std::string& name, const Eigen::MatrixXcd& m);

// Plotly's default palette (category10), so that colours match across figures.
inline constexpr const char* kOpen = "#1f77b4";    // open loop: blue (the paper's plant figure)
inline constexpr const char* kClosed = "#d62728";  // closed loop: red
const char* Colour(size_t k);

// Values rounded for the page: dB to 1e-3, which no plot resolves, keeps the page small.
double Round(double v, double step);
double Db(std::complex<double> z);
// 20 log10 |z| per entry, rounded to 1e-3 dB; null where not finite.
nlohmann::json DbArray(const Eigen::VectorXcd& z);
// The entries (rounded to `step` if > 0); null where not finite.
nlohmann::json Array(const Eigen::VectorXd& v, double step = 0.0);
// Phase in degrees, unwrapped along the grid so that lines do not jump at ±180°.
nlohmann::json PhaseArray(const Eigen::VectorXcd& z);

// A line trace; x "@f" is the shared analysis grid (Figures::arrays).
nlohmann::json Line(const std::string& name, nlohmann::json y, const std::string& colour,
                    const std::string& x = "@f", const std::string& dash = "solid",
                    double width = 1.5);
nlohmann::json LogAxis(const std::string& title);
nlohmann::json LinearAxis(const std::string& title);
// The log-axis range (in decades) f_c/3 … 3 f_c, clipped to the grid: where a bandgap shows.
nlohmann::json RangeAround(double fc, const lti::FrequencyGrid& grid);
// "x", "x2", … for subplot k (1-based).
std::string AxisName(const char* axis, int k);

// x_n/x_e open loop on the analysis grid, and in dB.
Eigen::VectorXcd OpenRatio(const Study& s);
Eigen::VectorXd OpenRatioDb(const Study& s);
// "x7/x1".
std::string RatioName(const Study& s);

// A CSV of columns of equal length with a header, 17 significant digits, "nan" where not finite.
std::string Columns(const std::vector<std::string>& names,
                    const std::vector<const Eigen::VectorXd*>& columns);
// 20 log10 |z| per entry.
Eigen::VectorXd DbOf(const Eigen::VectorXcd& z);

}  // namespace metabeam::report::internal
