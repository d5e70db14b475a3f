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
/// KV = K V and P = V^T K V: a factor block's kernel products and Gram matrix.
void gram(const Eigen::MatrixXd& K, const Eigen::MatrixXd& V, Eigen::MatrixXd& KV, Eigen::MatrixXd& P);

}  // namespace adfield
