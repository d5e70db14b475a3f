#pragma once
// The learner's kernels on row-major float buffers: the GEMM dispatch (oneDNN or ATen) and the
// vectorised epilogues of a layer (bias, ReLU, dropout) and of its backward pass.
#include <cstddef>
#include <cstdint>

namespace adfield {

/// Who multiplies the matrices: oneDNN (the CPU kernel library LibTorch ships with; AVX-512 when
/// the CPU has it) or LibTorch's ATen (which calls the BLAS behind libblas.so.3, here OpenBLAS).
enum class GemmBackend { onednn, aten };

/// Row-major C[M][N] = op(A) op(B) + beta C, op = transpose when ta / tb; on the calling thread.
/// std::runtime_error when oneDNN reports a failure.
void gemm(GemmBackend be, bool ta, bool tb, int M, int N, int K, const float* A, int lda, const float* B, int ldb,
          float beta, float* C, int ldc);

/// Dropout factors from 16-bit draws: dr[i] = 0 when bits[i] < below, else keep.
void bits_to_dropout(const std::uint16_t* bits, float* dr, std::size_t n, std::uint16_t below, float keep);

// Epilogues of a layer's GEMM on a [rows][w] block.
/// Training, hidden layers: h = relu(h + b) * dr, with mu = d(out)/d(pre-activation).
void bias_relu_dropout(float* h, const float* b, float* mu, const float* dr, std::size_t rows, std::size_t w);
/// Evaluation, hidden layers: h = relu(h + b).
void bias_relu(float* h, const float* b, std::size_t rows, std::size_t w);
/// The output layer: h += b.
void bias_add(float* h, const float* b, std::size_t rows, std::size_t w);

// Backward through a hidden layer.
/// d *= mu elementwise (through the ReLU and dropout).
void times(float* d, const float* mu, std::size_t n);
/// The bias gradient: out[j] = sum_i d[i][j].
void column_sums(const float* d, float* out, std::size_t rows, std::size_t w);

}  // namespace adfield
