// The learner's kernels (kernels.hpp): GEMMs through oneDNN or ATen, and the epilogues, each
// with AVX-512 and AVX2 clones picked at load time.
#include "dqn/kernels.hpp"

#include <ATen/ATen.h>
#include <oneapi/dnnl/dnnl.h>

#include <stdexcept>

#define ADFIELD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))

namespace adfield {

void gemm(GemmBackend be, bool ta, bool tb, int M, int N, int K, const float* A, int lda, const float* B, int ldb,
          float beta, float* C, int ldc) {
  if (M <= 0 || N <= 0) return;
  if (be == GemmBackend::onednn) {
    if (dnnl_sgemm(ta ? 'T' : 'N', tb ? 'T' : 'N', M, N, K, 1.0f, A, lda, B, ldb, beta, C, ldc) != dnnl_success)
      throw std::runtime_error("oneDNN sgemm failed");
    return;
  }
  // ATen: views of the same memory; addmm_out/mm_out hand them to the BLAS with these strides.
  const auto mat = [](const float* p, int rows, int cols, int ld, bool t) {
    at::Tensor v = at::from_blob(const_cast<float*>(p), {t ? cols : rows, t ? rows : cols}, {ld, 1}, at::kFloat);
    return t ? v.t() : v;
  };
  at::Tensor a = mat(A, M, K, lda, ta), b = mat(B, K, N, ldb, tb);
  at::Tensor c = at::from_blob(C, {M, N}, {ldc, 1}, at::kFloat);
  if (beta == 0.0f)
    at::mm_out(c, a, b);
  else
    at::addmm_out(c, c, a, b, beta, 1.0f);
}

__attribute__((target_clones("arch=skylake-avx512", "avx2", "default"))) void bits_to_dropout(
    const std::uint16_t* __restrict bits, float* __restrict dr, std::size_t n, std::uint16_t below, float keep) {
  for (std::size_t i = 0; i < n; ++i) dr[i] = bits[i] < below ? 0.0f : keep;
}

ADFIELD_CLONES void bias_relu_dropout(float* __restrict h, const float* __restrict b, float* __restrict mu,
                                      const float* __restrict dr, std::size_t rows, std::size_t w) {
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < w; ++j) {
      const std::size_t q = i * w + j;
      const float z = h[q] + b[j];
      mu[q] = z > 0.0f ? dr[q] : 0.0f;
      h[q] = z * mu[q];
    }
}

ADFIELD_CLONES void bias_relu(float* __restrict h, const float* __restrict b, std::size_t rows, std::size_t w) {
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < w; ++j) {
      const float z = h[i * w + j] + b[j];
      h[i * w + j] = z > 0.0f ? z : 0.0f;
    }
}

ADFIELD_CLONES void bias_add(float* __restrict h, const float* __restrict b, std::size_t rows, std::size_t w) {
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < w; ++j) h[i * w + j] += b[j];
}

ADFIELD_CLONES void times(float* __restrict d, const float* __restrict mu, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) d[i] *= mu[i];
}

ADFIELD_CLONES void column_sums(const float* __restrict d, float* __restrict out, std::size_t rows, std::size_t w) {
  for (std::size_t j = 0; j < w; ++j) out[j] = 0.0f;
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < w; ++j) out[j] += d[i * w + j];
}

}  // namespace adfield
