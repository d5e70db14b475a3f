#pragma once
// The learner's optimiser: Adam as torch.optim.Adam (betas 0.9/0.999, eps 1e-8, no weight decay)
// over flat float arrays, one fused vectorised pass, and the global gradient norm that clipping
// (torch.nn.utils.clip_grad_norm_) reads.
#include <cstddef>

namespace adfield {

/// The constants of Adam step t (1, 2, ...) at learning rate lr, with the gradient scaled by c
/// first (c = 1: no clipping).
struct AdamStep {
  float c = 1.0f;          ///< gradient scale
  float step_size = 0.0f;  ///< lr / (1 - 0.9^t)
  float sbc2 = 1.0f;       ///< sqrt(1 - 0.999^t)
  static AdamStep at(long long t, double lr, float c);
};

/// One Adam step over [0, n): p, m, v updated in place; g is scaled by s.c first and written back
/// (as clip_grad_norm_ does) unless s.c is 1. AVX-512 and AVX2 clones are picked at load time.
void adam_range(float* p, float* g, float* m, float* v, std::size_t n, const AdamStep& s);

/// Sum of g[i]^2 in double, in eight partial sums of a fixed order: vectorised, and the same
/// result on every machine path.
double sum_squares(const float* g, std::size_t n);

}  // namespace adfield
