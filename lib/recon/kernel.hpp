#pragma once
// The smoother's prior kernel (smoother.hpp): the squared-exponential correlation of one axis
// and the Gram products a block of factor vectors needs under it; its memory in time.
#include <vector>

#include <Eigen/Core>

namespace adfield {

/// K[i, j] = exp(-(i - j)^2 / (2 l^2)), n x n, l in cells.
Eigen::MatrixXd se_kernel(int n, double length);
/// The prior's memory: exp(-lag / lambda) for lag = 0 .. max_lag steps, every entry 1 when
/// lambda is 0 (never forgets; multiplying by it changes no bit).
std::vector<double> memory_decay(double lambda, int max_lag);
/// KV = K V and P = V^T K V: a factor block's kernel products and Gram matrix, with K whole. The
/// smoother uses factor_gram; this one is the reference the tests check it against and the
/// baseline bench/smoother times it beside.
void gram(const Eigen::MatrixXd& K, const Eigen::MatrixXd& V, Eigen::MatrixXd& KV, Eigen::MatrixXd& P);

/// F (n x r) with F F^T = K up to a positive semi-definite remainder whose trace is at most
/// rel_trace of K's (pivoted Cholesky, stopped there; the remainder's entries are at most its
/// trace). r is K's numerical rank: 49 of 98 for se_kernel at 6 cells, 29 at 12, 90 at 3.
Eigen::MatrixXd kernel_factor(const Eigen::MatrixXd& K, double rel_trace = 1e-15);
/// W = F^T V and P = W^T W = V^T F F^T V (both triangles): gram()'s P under K = F F^T, in
/// 2 r n c + r c^2 flops against gram's 2 n^2 c + 2 n c^2 (bench/smoother prints both).
void factor_gram(const Eigen::MatrixXd& F, const Eigen::MatrixXd& V, Eigen::MatrixXd& W, Eigen::MatrixXd& P);

}  // namespace adfield
