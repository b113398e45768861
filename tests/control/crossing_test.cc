// The bracket refinement behind the gain-limit searches (src/internal/crossing.h).

#include "internal/crossing.h"

#include <gtest/gtest.h>

#include <cmath>

namespace metabeam::internal {
namespace {

// Runs RefineCrossing on `f` over [lo, hi]; returns the result and counts the evaluations.
template <typename F>
double Refine(F f, double lo, double hi, double tolerance, int* evaluations) {
  *evaluations = 0;
  auto counted = [&](double x) {
    ++*evaluations;
    return f(x);
  };
  return RefineCrossing(counted, lo, f(lo), hi, f(hi), tolerance);
}

TEST(RefineCrossingTest, ASmoothCrossingIsFoundFromTheStableSideInFewSteps) {
  const double root = std::sqrt(2.0);
  int evaluations = 0;
  const double x = Refine([&](double s) { return s * s * s - root * root * root; }, 1.0, 2.0, 1e-10,
                          &evaluations);
  // The stable end of a bracket of relative width 1e-10.
  EXPECT_LT(x, root);
  EXPECT_LE(root - x, 1e-10 * root);
  // Bisection needs log2(1/1e-10) ≈ 34 halvings of [1, 2].
  EXPECT_LE(evaluations, 12);
}

TEST(RefineCrossingTest, AJumpIsBracketedAsTightlyAsByBisection) {
  // No interpolation helps on a step: the search must still close the bracket.
  const double root = 0.3;
  int evaluations = 0;
  const double x =
      Refine([&](double s) { return s < root ? -1.0 : 1.0; }, 0.0, 1.0, 1e-8, &evaluations);
  EXPECT_LT(x, root);
  EXPECT_LE(root - x, 1e-8);
  EXPECT_LE(evaluations, 4 * 27);  // a small multiple of bisection's log2(1e8) ≈ 27
}

TEST(RefineCrossingTest, ACrossingAtTheBracketsEdgeIsReturnedOnItsStableSide) {
  // f vanishes at hi exactly: 0 counts as not stable, so the result stays below hi.
  int evaluations = 0;
  const double x = Refine([](double s) { return s - 1.0; }, 0.5, 1.0, 1e-9, &evaluations);
  EXPECT_LT(x, 1.0);
  EXPECT_GE(x, 1.0 - 1e-9);
}

TEST(RefineCrossingTest, AnInfiniteValueFallsBackToBisection) {
  // −∞ on the stable side (a loop without poles) leaves no line to interpolate.
  int evaluations = 0;
  const double x =
      Refine([](double s) { return s < 0.7 ? -INFINITY : 1.0; }, 0.0, 1.0, 1e-6, &evaluations);
  EXPECT_LT(x, 0.7);
  EXPECT_LE(0.7 - x, 1e-6);
}

}  // namespace
}  // namespace metabeam::internal
