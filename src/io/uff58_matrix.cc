// UFF dataset 58 records and FRF matrices: assembling a matrix from the records of a file, and
// the records that represent a matrix.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "io/internal/text.h"
#include "io/internal/uff58_format.h"
#include "metabeam/io/uff58.h"

namespace metabeam::io {
namespace {

using internal::DofLabel;
using internal::IsNone;
using internal::RoundE13;
using internal::Trim;

constexpr struct {
  FunctionType type;
  int code;
} kFunctionCodes[] = {
    {FunctionType::kTimeResponse, 1},
    {FunctionType::kAutoSpectrum, 2},
    {FunctionType::kCrossSpectrum, 3},
    {FunctionType::kFrf, 4},
    {FunctionType::kTransmissibility, 5},
    {FunctionType::kCoherence, 6},
    {FunctionType::kPsd, 9},
};

// Two records share an abscissa when every point agrees to this fraction of the largest |x|:
// records of one file share it exactly, and this only absorbs the rounding of x_min + k·dx.
constexpr double kAbscissaTolerance = 1e-9;

// The bytes of a UTF-8 string cut to at most `max` bytes without splitting a character.
std::string CutUtf8(const std::string& s, size_t max) {
  if (s.size() <= max) return s;
  size_t n = max;
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;
  return s.substr(0, n);
}

FunctionType FunctionTypeOfCode(int code, size_t index, const Uff58Record& r,
                                const std::string& source) {
  for (const auto& c : kFunctionCodes) {
    if (c.code == code) return c.type;
  }
  throw std::invalid_argument(fmt::format(
      "AssembleFrfMatrix(): record {} (dataset at line {}) is function type {} ({}), which has "
      "no FrfMatrix counterpart; expected 1 time response, 2 auto spectrum, 3 cross spectrum, 4 "
      "FRF, 5 transmissibility, 6 coherence or 9 PSD (file {}).",
      index + 1, r.line, code, Uff58FunctionName(code), source));
}

}  // namespace

int Uff58FunctionCode(FunctionType type) {
  for (const auto& c : kFunctionCodes) {
    if (c.type == type) return c.code;
  }
  return 0;
}

FrfMatrix AssembleFrfMatrix(const std::vector<Uff58Record>& records, const std::string& source) {
  const auto name = [&](size_t i) {
    return fmt::format("record {} (dataset at line {})", i + 1, records[i].line);
  };
  const auto fail = [&](const std::string& what) {
    throw std::invalid_argument(fmt::format("AssembleFrfMatrix(): {} (file {}).", what, source));
  };
  if (records.empty()) fail("there are no dataset 58 records to assemble");
  // FRF records with coherence records beside them: the matrix of the FRFs, with the coherence
  // of each pair.
  {
    std::vector<Uff58Record> frf, coherence;
    bool other = false;
    for (const Uff58Record& r : records) {
      if (r.function_type == Uff58FunctionCode(FunctionType::kFrf)) {
        frf.push_back(r);
      } else if (r.function_type == Uff58FunctionCode(FunctionType::kCoherence)) {
        coherence.push_back(r);
      } else {
        other = true;
      }
    }
    if (!other && !frf.empty() && !coherence.empty()) {
      // The records are numbered among their own kind in the messages; the lines are the file's.
      FrfMatrix result = AssembleFrfMatrix(frf, source + ", its FRF records counted alone");
      const FrfMatrix c =
          AssembleFrfMatrix(coherence, source + ", its coherence records counted alone");
      const auto same = [](const ChannelInfo& a, const ChannelInfo& b) {
        return a.node == b.node && a.direction == b.direction;
      };
      const auto order = [&](const std::vector<ChannelInfo>& want,
                             const std::vector<ChannelInfo>& have, const char* side) {
        std::vector<int> index;
        for (const ChannelInfo& w : want) {
          const auto it = std::find_if(have.begin(), have.end(),
                                       [&](const ChannelInfo& h) { return same(w, h); });
          if (it == have.end()) {
            fail(fmt::format(
                "no coherence record holds {} {}: coherence beside an FRF needs a record for "
                "every pair of the FRF's",
                side, DofLabel(w.node, w.direction)));
          }
          index.push_back(static_cast<int>(it - have.begin()));
        }
        if (have.size() != want.size()) {
          fail(fmt::format("the coherence records hold {} {}s and the FRF records {}", have.size(),
                           side, want.size()));
        }
        return index;
      };
      const std::vector<int> oi = order(result.outputs, c.outputs, "response");
      const std::vector<int> ii = order(result.inputs, c.inputs, "reference");
      const lti::FrequencyResponse& g = result.response;
      const Eigen::VectorXd fr = g.grid().hz(), fc = c.response.grid().hz();
      if (fr.size() != fc.size() ||
          !((fr - fc).cwiseAbs().array() <= kAbscissaTolerance * fr.cwiseAbs().maxCoeff()).all()) {
        fail(
            fmt::format("the coherence records have {} points and the FRF records {}, or another "
                        "abscissa; both must share one",
                        fc.size(), fr.size()));
      }
      lti::FrequencyResponse gamma(g.grid(), g.num_outputs(), g.num_inputs(), g.input_names(),
                                   g.output_names());
      for (int k = 0; k < g.num_frequencies(); ++k)
        for (int j = 0; j < g.num_inputs(); ++j)
          for (int i = 0; i < g.num_outputs(); ++i)
            gamma(k, i, j) =
                c.response(k, oi[static_cast<size_t>(i)], ii[static_cast<size_t>(j)]).real();
      result.coherence = std::move(gamma);
      try {
        result.Validate();
      } catch (const std::invalid_argument& e) {
        fail(e.what());
      }
      return result;
    }
  }
  const Uff58Record& first = records.front();
  for (size_t i = 1; i < records.size(); ++i) {
    if (records[i].function_type != first.function_type) {
      fail(fmt::format(
          "{} is function type {} ({}), but record 1 is {} ({}); a matrix holds one "
          "function type",
          name(i), records[i].function_type, Uff58FunctionName(records[i].function_type),
          first.function_type, Uff58FunctionName(first.function_type)));
    }
  }
  const FunctionType function = FunctionTypeOfCode(first.function_type, 0, first, source);

  // Abscissa unit → factor to the grid's Hz (or s for time responses).
  const std::string unit(Trim(first.abscissa.unit));
  double scale = 0.0;
  if (function == FunctionType::kTimeResponse) {
    if (IsNone(unit) || unit == "s" || unit == "sec") scale = 1.0;
    if (unit == "ms") scale = 1e-3;
  } else {
    if (IsNone(unit) || unit == "Hz" || unit == "hz" || unit == "HZ") scale = 1.0;
    if (unit == "kHz") scale = 1e3;
    if (unit == "rad/s") scale = 1.0 / lti::kTwoPi;
  }
  if (scale == 0.0) {
    fail(fmt::format(
        "record 1 (dataset at line {}) has the abscissa unit \"{}\"; expected {}", first.line, unit,
        function == FunctionType::kTimeResponse ? "s, ms or NONE" : "Hz, kHz, rad/s or NONE"));
  }

  // The abscissa of every record; even records built in memory may leave x empty.
  std::vector<std::vector<double>> xs(records.size());
  for (size_t i = 0; i < records.size(); ++i) {
    const Uff58Record& r = records[i];
    if (r.x.size() == r.y.size()) {
      xs[i] = r.x;
    } else if (r.even && r.x.empty()) {
      xs[i].resize(r.y.size());
      for (size_t k = 0; k < r.y.size(); ++k) xs[i][k] = r.x_min + static_cast<double>(k) * r.dx;
    } else {
      fail(fmt::format("{} has {} abscissa values for {} points", name(i), r.x.size(), r.y.size()));
    }
  }
  const std::vector<double>& x = xs[0];
  double x_max = 0.0;
  for (size_t k = 0; k < x.size(); ++k) {
    if (!std::isfinite(x[k]) || x[k] < 0.0 || (k > 0 && !(x[k] > x[k - 1]))) {
      fail(fmt::format(
          "record 1 (dataset at line {}): the abscissa must be finite, >= 0 and "
          "strictly increasing; point {} is {}{}",
          first.line, k + 1, x[k], k > 0 ? fmt::format(" after {}", x[k - 1]) : std::string()));
    }
    x_max = std::max(x_max, std::abs(x[k]));
  }
  for (size_t i = 1; i < records.size(); ++i) {
    const std::vector<double>& xi = xs[i];
    if (xi.size() != x.size()) {
      fail(
          fmt::format("{} has {} points, but record 1 has {}; all records must share one "
                      "abscissa",
                      name(i), xi.size(), x.size()));
    }
    for (size_t k = 0; k < x.size(); ++k) {
      if (!(std::abs(xi[k] - x[k]) <= kAbscissaTolerance * x_max)) {
        fail(
            fmt::format("{} has the abscissa value {} at point {}, but record 1 has {}; all "
                        "records must share one abscissa",
                        name(i), xi[k], k + 1, x[k]));
      }
    }
  }

  // Channels by (node, direction) in order of first appearance. The entity names are not part
  // of the key: tools write them inconsistently, while node and direction identify the DOF.
  using Key = std::pair<int, int>;
  std::vector<Key> out_keys, in_keys;
  std::vector<size_t> out_first, in_first;  // index of each channel's first record
  std::map<Key, int> out_index, in_index;
  std::map<std::pair<int, int>, size_t> cell;  // (i, j) → record index
  for (size_t r = 0; r < records.size(); ++r) {
    const Key o{records[r].response_node, records[r].response_direction};
    const Key in{records[r].reference_node, records[r].reference_direction};
    if (!out_index.count(o)) {
      out_index[o] = static_cast<int>(out_keys.size());
      out_keys.push_back(o);
      out_first.push_back(r);
    }
    if (!in_index.count(in)) {
      in_index[in] = static_cast<int>(in_keys.size());
      in_keys.push_back(in);
      in_first.push_back(r);
    }
    const std::pair<int, int> ij{out_index[o], in_index[in]};
    if (const auto it = cell.find(ij); it != cell.end()) {
      fail(fmt::format(
          "{} and {} both hold response {} / reference {} (UFF channels are told "
          "apart by node and direction)",
          name(it->second), name(r), DofLabel(o.first, o.second), DofLabel(in.first, in.second)));
    }
    cell[ij] = r;
  }
  const int p = static_cast<int>(out_keys.size()), m = static_cast<int>(in_keys.size());
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < p; ++i) {
      if (!cell.count({i, j})) {
        fail(
            fmt::format("no record holds response {} / reference {}; a {}×{} matrix needs a "
                        "record for every pair",
                        DofLabel(out_keys[i].first, out_keys[i].second),
                        DofLabel(in_keys[j].first, in_keys[j].second), p, m));
      }
    }
  }

  // Channel names: id4/id5 when they name the channels consistently, else the entity names,
  // else the DOF labels; repeated names get their DOF appended.
  const auto names = [&](const std::vector<Key>& keys, bool outputs) {
    const size_t count = keys.size();
    std::vector<std::string> ids(count);
    bool use_ids = true;
    std::vector<bool> seen(count, false);
    for (const Uff58Record& r : records) {
      const Key k = outputs ? Key{r.response_node, r.response_direction}
                            : Key{r.reference_node, r.reference_direction};
      const int c = (outputs ? out_index : in_index).at(k);
      const std::string id(Trim(outputs ? r.id4 : r.id5));
      if (IsNone(id) || (seen[c] && ids[c] != id)) use_ids = false;
      ids[c] = id;
      seen[c] = true;
    }
    if (use_ids && std::set<std::string>(ids.begin(), ids.end()).size() != count) use_ids = false;
    std::vector<std::string> result(count);
    std::set<std::string> taken;
    for (size_t c = 0; c < count; ++c) {
      const Uff58Record& r = records[outputs ? out_first[c] : in_first[c]];
      const std::string entity(Trim(outputs ? r.response_entity : r.reference_entity));
      const std::string dof = DofLabel(keys[c].first, keys[c].second);
      std::string n = use_ids ? ids[c] : (!IsNone(entity) ? entity : dof);
      if (taken.count(n)) n += " (" + dof + ")";
      taken.insert(n);
      result[c] = n;
    }
    return result;
  };
  const std::vector<std::string> out_names = names(out_keys, true);
  const std::vector<std::string> in_names = names(in_keys, false);

  // The grid in rad/s, checked here so that the message names the source.
  Eigen::VectorXd omega(static_cast<Eigen::Index>(x.size()));
  for (size_t k = 0; k < x.size(); ++k) {
    const auto e = static_cast<Eigen::Index>(k);
    omega(e) = lti::kTwoPi * (x[k] * scale);
    if (!std::isfinite(omega(e)) || (e > 0 && !(omega(e) > omega(e - 1)))) {
      fail(
          fmt::format("record 1 (dataset at line {}): the abscissa value {} at point {} gives "
                      "no finite, strictly increasing frequency grid",
                      first.line, x[k], k + 1));
    }
  }
  FrfMatrix result;
  result.function = function;
  result.response =
      lti::FrequencyResponse(lti::FrequencyGrid(std::move(omega)), p, m, in_names, out_names);
  for (int i = 0; i < p; ++i) {
    const Uff58Record& r = records[out_first[i]];
    const std::string u(Trim(r.ordinate.unit));
    result.outputs.push_back(
        {out_names[i], out_keys[i].first, out_keys[i].second, IsNone(u) ? std::string() : u});
  }
  for (int j = 0; j < m; ++j) {
    const Uff58Record& r = records[in_first[j]];
    const std::string u(Trim(r.denominator.unit));
    result.inputs.push_back(
        {in_names[j], in_keys[j].first, in_keys[j].second, IsNone(u) ? std::string() : u});
  }
  for (const auto& [ij, r] : cell) {
    const Uff58Record& rec = records[r];
    for (size_t k = 0; k < x.size(); ++k) {
      const std::complex<double> v = rec.y[k];
      if (!std::isfinite(v.real()) || !std::isfinite(v.imag())) {
        fail(fmt::format("{}: the value at point {} (x = {}) is not finite", name(r), k + 1, x[k]));
      }
      result.response(static_cast<int>(k), ij.first, ij.second) = v;
    }
  }
  return result;
}

std::vector<Uff58Record> FrfRecords(const FrfMatrix& m) {
  m.Validate();
  const lti::FrequencyResponse& G = m.response;
  const Eigen::VectorXd hz = G.grid().hz();
  const int F = G.num_frequencies(), p = G.num_outputs(), n_in = G.num_inputs();
  const bool time = m.function == FunctionType::kTimeResponse;

  // Even spacing only when the E13.5 x_min and dx reproduce the grid: the reader rebuilds x
  // from them, and a rounded dx would drift over many points, while uneven records keep each
  // point to 6 digits.
  bool even = F >= 2;
  double x0 = 0.0, dx = 0.0;
  if (even) {
    x0 = RoundE13(hz(0));
    dx = RoundE13((hz(F - 1) - hz(0)) / (F - 1));
    const double x_max = std::max(std::abs(hz(0)), std::abs(hz(F - 1)));
    for (int k = 0; k < F && even; ++k) {
      even = std::abs(x0 + k * dx - hz(k)) <= kAbscissaTolerance * x_max;
    }
  }

  // Distinct (node, direction) pairs are kept; otherwise channel i becomes node i + 1.
  const auto dofs = [](const std::vector<ChannelInfo>& channels) {
    std::vector<std::pair<int, int>> keys;
    for (const ChannelInfo& c : channels) keys.emplace_back(c.node, c.direction);
    if (std::set<std::pair<int, int>>(keys.begin(), keys.end()).size() != keys.size()) {
      for (size_t i = 0; i < keys.size(); ++i) keys[i].first = static_cast<int>(i) + 1;
    }
    return keys;
  };
  const std::vector<std::pair<int, int>> out_dofs = dofs(m.outputs), in_dofs = dofs(m.inputs);
  const auto entity = [](const std::string& s) {
    return s.empty() ? std::string("NONE") : CutUtf8(s, 10);
  };
  const auto unit = [](const std::string& s) {
    return s.empty() ? std::string("NONE") : CutUtf8(s, 20);
  };
  std::string function_label = ToString(m.function);
  if (m.function == FunctionType::kFrf) function_label = "FRF";
  if (m.function == FunctionType::kPsd) function_label = "PSD";

  std::vector<Uff58Record> records;
  records.reserve(static_cast<size_t>(p) * n_in);
  for (int j = 0; j < n_in; ++j) {
    for (int i = 0; i < p; ++i) {
      const ChannelInfo& out = m.outputs[i];
      const ChannelInfo& in = m.inputs[j];
      Uff58Record r;
      r.id1 = CutUtf8(fmt::format("{} {} / {}", function_label, out.name, in.name), 80);
      r.id2 = "NONE";
      r.id3 = "NONE";
      r.id4 = CutUtf8(out.name, 80);
      r.id5 = CutUtf8(in.name, 80);
      r.function_type = Uff58FunctionCode(m.function);
      r.response_entity = entity(out.name);
      r.response_node = out_dofs[i].first;
      r.response_direction = out_dofs[i].second;
      r.reference_entity = entity(in.name);
      r.reference_node = in_dofs[j].first;
      r.reference_direction = in_dofs[j].second;
      r.ordinate_type = 6;
      r.even = even;
      r.x_min = even ? x0 : 0.0;
      r.dx = even ? dx : 0.0;
      r.abscissa = time ? Uff58Record::Axis{17, 0, 0, 0, "Time", "s"}
                        : Uff58Record::Axis{18, 0, 0, 0, "Frequency", "Hz"};
      r.ordinate = {0, 0, 0, 0, CutUtf8(out.name, 20), unit(out.unit)};
      r.denominator = {0, 0, 0, 0, CutUtf8(in.name, 20), unit(in.unit)};
      r.z = {0, 0, 0, 0, "NONE", "NONE"};
      r.x.resize(static_cast<size_t>(F));
      r.y.resize(static_cast<size_t>(F));
      for (int k = 0; k < F; ++k) {
        r.x[k] = even ? x0 + k * dx : hz(k);
        r.y[k] = G(k, i, j);
      }
      records.push_back(std::move(r));
    }
  }
  return records;
}

}  // namespace metabeam::io
