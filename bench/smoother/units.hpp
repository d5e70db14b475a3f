#pragma once
// bench/smoother's section 0 (units.cpp).
namespace adfield::bench {

/// One log likelihood of the fit subset (300 measurements of a 300-step sweep on 100 x 100), ms.
double subset_eval_ms();
/// Prints section 0: the propagator, the factor vectors, one subset likelihood, the Gram matrix,
/// each beside its baseline.
void time_units();

}  // namespace adfield::bench
