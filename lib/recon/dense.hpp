#pragma once
// The few dense kernels the smoother needs, on column-major Eigen matrices, through OpenBLAS
// (BLAS level 3 and LAPACK's Cholesky; its kernels use the machine's AVX-512, Eigen's here only
// SSE2). At m = 1204 Eigen's LLT alone takes longer than the whole solve through OpenBLAS
// (bench/smoother prints both).
// OpenBLAS runs single-threaded here: the tools run episodes in parallel instead.
#include <Eigen/Core>

namespace adfield::dense {

using Mat = Eigen::MatrixXd;  // column-major
using Ref = Eigen::Ref<Mat>;
using CRef = Eigen::Ref<const Mat>;

/// C = alpha * op(A) op(B) + beta * C (op: transpose when the flag is set). C must be sized.
void gemm(bool ta, bool tb, double alpha, const CRef& A, const CRef& B, double beta, Ref C);
/// C = A^T A, both triangles (BLAS syrk on the lower one, mirrored). C must be sized.
void gram_tn(const CRef& A, Ref C);
/// In-place lower Cholesky of A's lower triangle (the upper one is left as it was).
/// Returns false when A is not positive definite.
bool potrf_lower(Ref A);
/// B <- B L^{-T} (right side, L lower triangular): the new rows of an extended Cholesky factor.
void trsm_right_lower_trans(const CRef& L, Ref B);
/// B <- L^{-1} B or, with trans, L^{-T} B (left side, L lower triangular).
void trsm_left_lower(const CRef& L, Ref B, bool trans);
/// Forces OpenBLAS to one thread (once per process).
void single_thread();

}  // namespace adfield::dense
