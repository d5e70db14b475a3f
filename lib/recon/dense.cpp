#include "recon/dense.hpp"

#include <cblas.h>

#include <mutex>

extern "C" void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info);

namespace adfield::dense {

namespace {
int ld(Eigen::Index outer) { return static_cast<int>(outer < 1 ? 1 : outer); }
}  // namespace

void single_thread() {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
}

void gemm(bool ta, bool tb, double alpha, const CRef& A, const CRef& B, double beta, Ref C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  const int k = static_cast<int>(ta ? A.rows() : A.cols());
  if (m == 0 || n == 0) return;
  if (k == 0) {
    C *= beta;
    return;
  }
  cblas_dgemm(CblasColMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, m, n, k, alpha, A.data(),
              ld(A.outerStride()), B.data(), ld(B.outerStride()), beta, C.data(), ld(C.outerStride()));
}

void gram_tn(const CRef& A, Ref C) {
  const int n = static_cast<int>(C.rows()), k = static_cast<int>(A.rows());
  if (n == 0) return;
  if (k == 0) {
    C.setZero();
    return;
  }
  cblas_dsyrk(CblasColMajor, CblasLower, CblasTrans, n, k, 1.0, A.data(), ld(A.outerStride()), 0.0, C.data(),
              ld(C.outerStride()));
  for (int j = 1; j < n; ++j)
    for (int i = 0; i < j; ++i) C(i, j) = C(j, i);
}

bool potrf_lower(Ref A) {
  const int n = static_cast<int>(A.rows());
  if (n == 0) return true;
  const int lda = ld(A.outerStride());
  int info = 0;
  dpotrf_("L", &n, A.data(), &lda, &info);
  return info == 0;
}

void trsm_right_lower_trans(const CRef& L, Ref B) {
  if (B.rows() == 0 || B.cols() == 0) return;
  cblas_dtrsm(CblasColMajor, CblasRight, CblasLower, CblasTrans, CblasNonUnit, static_cast<int>(B.rows()),
              static_cast<int>(B.cols()), 1.0, L.data(), ld(L.outerStride()), B.data(), ld(B.outerStride()));
}

void trsm_left_lower(const CRef& L, Ref B, bool trans) {
  if (B.rows() == 0 || B.cols() == 0) return;
  cblas_dtrsm(CblasColMajor, CblasLeft, CblasLower, trans ? CblasTrans : CblasNoTrans, CblasNonUnit,
              static_cast<int>(B.rows()), static_cast<int>(B.cols()), 1.0, L.data(), ld(L.outerStride()), B.data(),
              ld(B.outerStride()));
}

}  // namespace adfield::dense
