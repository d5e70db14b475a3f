// The fused Adam pass and the gradient norm (adam.hpp). This file is compiled with
// -fno-math-errno so sqrt vectorises.
#include "dqn/adam.hpp"

#include <cmath>

#define ADFIELD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))

namespace adfield {

AdamStep AdamStep::at(long long t, double lr, float c) {
  const double bc1 = 1.0 - std::pow(0.9, double(t)), bc2 = 1.0 - std::pow(0.999, double(t));
  AdamStep s;
  s.c = c;
  s.step_size = static_cast<float>(lr / bc1);
  s.sbc2 = static_cast<float>(std::sqrt(bc2));
  return s;
}

namespace {
ADFIELD_CLONES void adam_kernel(float* __restrict p, float* __restrict g, float* __restrict m, float* __restrict v,
                                std::size_t n, float c, float step_size, float sbc2) {
  const float b1 = 0.9f, b2 = 0.999f, eps = 1e-8f;
  if (c == 1.0f) {  // no clipping: the gradient stays as it is (one array fewer to write)
    for (std::size_t i = 0; i < n; ++i) {
      const float gi = g[i];
      m[i] = b1 * m[i] + (1.0f - b1) * gi;
      v[i] = b2 * v[i] + (1.0f - b2) * gi * gi;
      p[i] -= step_size * m[i] / (std::sqrt(v[i]) / sbc2 + eps);
    }
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const float gi = g[i] * c;
    g[i] = gi;
    m[i] = b1 * m[i] + (1.0f - b1) * gi;
    v[i] = b2 * v[i] + (1.0f - b2) * gi * gi;
    p[i] -= step_size * m[i] / (std::sqrt(v[i]) / sbc2 + eps);
  }
}

ADFIELD_CLONES double sum_squares_kernel(const float* __restrict g, std::size_t n) {
  double s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8)
    for (int k = 0; k < 8; ++k) s[k] += double(g[i + k]) * g[i + k];
  for (; i < n; ++i) s[0] += double(g[i]) * g[i];
  return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
}
}  // namespace

void adam_range(float* p, float* g, float* m, float* v, std::size_t n, const AdamStep& s) {
  adam_kernel(p, g, m, v, n, s.c, s.step_size, s.sbc2);
}

double sum_squares(const float* g, std::size_t n) { return sum_squares_kernel(g, n); }

}  // namespace adfield
