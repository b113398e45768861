#pragma once
// The figures of the paper's explanations (study/paper.h), each built from Study::paper; the
// caller includes only those whose data exist.

#include "metabeam/report/report.h"

namespace metabeam::report::internal {

// α, Cβ and D of x_n/x_1 beside 1/D, for each coupling factor (needs Study::paper.mechanism).
Figure MechanismFigure(const Study& s);
// The per-cell gain study: targets × metrics, three configurations each.
Figure GainStudyFigure(const Study& s);
// The collocated loop gain and its dip, with and without the high-pass (a beam model).
Figure HighPassDipFigure(const Study& s);
// Depth, mean and band width against the target frequency (a beam model).
Figure TrendFigure(const Study& s);
// Mean attenuation against spillover over ζ and gain, the limit and the design.
Figure TradeOffFigure(const Study& s);
// Two groups of cells at two targets, as the targets approach (Study::paper.two_bands).
Figure TwoBandsFigure(const Study& s);
// The graded array against the best uniform design for Study::graded's band.
Figure GradedFigure(const Study& s);

// The data behind those figures: mechanism.csv, gain_study.csv, highpass_dip.csv, trend.csv
// (each only where its figure exists).
void PutPaperData(const Study& s, ReportFolder& folder);

}  // namespace metabeam::report::internal
