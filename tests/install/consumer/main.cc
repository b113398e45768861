// A downstream program against an installed metabeam: one cell on a one-mode plant, closed by
// the default resonant low-pass controller, checked against the closed form of its gain limit.
// Exits 0 when every check holds, 1 otherwise.

#include <metabeam/control/resonant_bank.h>
#include <metabeam/control/stability.h>
#include <metabeam/lti/plant.h>
#include <metabeam/lti/state_space.h>
#include <metabeam/report/report.h>
#include <metabeam/study/json.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <exception>
#include <numbers>

namespace {

// G(0) of a 2-state model is one 2×2 LU solve: exact to a few units in the last place.
constexpr double kQuasiStaticTolerance = 1e-12;
// FindGainLimit bisects to 1e-10 relative, and the stability margin of its eigenvalue verdict
// moves the crossing by about as much again; 1e-8 leaves a factor of 50.
constexpr double kGainLimitTolerance = 1e-8;

bool Near(const char* what, double got, double want, double relative_tolerance) {
  const bool ok = std::abs(got - want) <= relative_tolerance * std::abs(want);
  std::printf("%-28s %.12g (closed form %.12g) %s\n", what, got, want, ok ? "ok" : "WRONG");
  return ok;
}

int Run() {
  namespace mb = metabeam;
  // One mode at 300 Hz, 2 % damped, collocated: G(s) = c / (s² + 2 ζ_p ω_p s + ω_p²).
  const double omega_p = 2.0 * std::numbers::pi * 300.0;
  const double zeta_p = 0.02;
  const double qs_gain = 0.4;  // G(0) = c / ω_p², V/V
  const double c = qs_gain * omega_p * omega_p;
  Eigen::MatrixXd A(2, 2), B(2, 1), C(1, 2), D(1, 1);
  A << 0.0, 1.0, -omega_p * omega_p, -2.0 * zeta_p * omega_p;
  B << 0.0, 1.0;
  C << c, 0.0;
  D << 0.0;
  const mb::lti::Plant plant(mb::lti::StateSpace(A, B, C, D), {.actuators = {0}, .sensors = {0}});

  // The default bank: f_c = 500 Hz, ζ = 0.1, g = 0.5 / |G^qs|, σ = −sign(G^qs).
  const mb::control::ControllerBank bank =
      mb::control::MakeResonantBank(plant, mb::control::ResonantBankSpec{});
  const mb::control::StabilityReport stability = mb::control::AnalyzeStability(plant, bank);
  std::printf("%-28s %s\n", "verdict", stability.message.c_str());

  // The closed loop's characteristic polynomial is
  // (s² + 2ζ_p ω_p s + ω_p²)(s² + 2ζ ω_c s + ω_c²) − g c ω_c²: the gain lowers only the constant
  // coefficient, ω_c² (ω_p² − g c), and lowering it keeps the other Routh–Hurwitz conditions of
  // the stable open loop. The loop is therefore stable exactly for g < ω_p² / c = 1 / G^qs.
  const mb::control::GainLimit limit = mb::control::FindGainLimit(plant, bank);
  bool ok = stability.stable;
  ok &= limit.status == mb::control::GainLimitStatus::kFound;
  ok &=
      Near("quasi-static limit 1/|G^qs|", limit.qs_limit(0), 1.0 / qs_gain, kQuasiStaticTolerance);
  ok &= Near("gain limit", limit.gain_limit, omega_p * omega_p / c, kGainLimitTolerance);
  ok &= Near("gain scale limit", limit.scale_limit, 2.0, kGainLimitTolerance);

  // The report's and the study's headers, with their JSON types, compile here; the 6 dB band
  // is the one a summary quotes.
  const mb::report::Figure figure;
  ok &= figure.traces() == 0;
  ok &= mb::analysis::PreferredBandIndex({3.0, 6.0, 10.0}) == 1;
  ok &= mb::study::GainScaleJson(limit).get<double>() == limit.scale_limit;
  std::printf("%s\n", ok ? "consumer: every check holds" : "consumer: a check failed");
  return ok ? 0 : 1;
}

}  // namespace

int main() {
  try {
    return Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
