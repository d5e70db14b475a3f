// bench-icp: this project's point-to-line ICP (lib/localization) against PCL's
// IterativeClosestPoint (with its planar TransformationEstimation2D), side by side on the same
// scans: N random poses in the default arena, one LiDAR scan each (720 beams, 0.01 m noise), and
// the same initial guess for both (the true pose disturbed by N(0, 3 cm) per axis and N(0, 1.5 deg)).
// Ours matches each point to the nearest wall as a segment (the arena's wall grid); PCL's target is
// the walls sampled every 1 cm (a point cloud is what it takes). Prints scans/s (median of R rounds, one core)
// and the errors of both, and the ratios.
//   bench-icp [SCANS=2000] [ROUNDS=3]
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_2D.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "common/clock.hpp"
#include "localization/icp.hpp"
#include "robots/lidar.hpp"

using namespace adfield;

namespace {

constexpr double kSampling = 0.01;  // m: PCL's target cloud, a sample every centimetre of wall

struct Case {
  Pose2 truth, guess;
  std::vector<Eigen::Vector2d> points;
};

struct Outcome {
  std::vector<Pose2> poses;
  int failed = 0;
};

struct Score {
  double pos_rmse = 0, pos_max = 0, yaw_rmse = 0, yaw_max = 0;
};

Score score(const std::vector<Case>& cases, const Outcome& o) {
  Score s;
  for (size_t i = 0; i < cases.size(); ++i) {
    const double dp = std::hypot(o.poses[i].x - cases[i].truth.x, o.poses[i].y - cases[i].truth.y);
    const double dy = std::abs(wrap_angle(o.poses[i].yaw - cases[i].truth.yaw));
    s.pos_rmse += dp * dp;
    s.yaw_rmse += dy * dy;
    s.pos_max = std::max(s.pos_max, dp);
    s.yaw_max = std::max(s.yaw_max, dy);
  }
  s.pos_rmse = std::sqrt(s.pos_rmse / cases.size());
  s.yaw_rmse = std::sqrt(s.yaw_rmse / cases.size());
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::stoi(argv[1]) : 2000;
  const int rounds = argc > 2 ? std::stoi(argv[2]) : 3;
  const Arena arena = default_arena();
  LidarParams lp;
  Lidar lidar(lp, 17);
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> ux(-0.3, 5.2), uyaw(-M_PI, M_PI);
  std::normal_distribution<double> dpos(0.0, 0.03), dyaw(0.0, 1.5 * M_PI / 180);
  std::vector<Case> cases;
  while (static_cast<int>(cases.size()) < n) {
    const Pose2 t{ux(rng), ux(rng), uyaw(rng)};
    if (!arena.free(t.position(), 0.105)) continue;
    Case c{t, Pose2{t.x + dpos(rng), t.y + dpos(rng), wrap_angle(t.yaw + dyaw(rng))}, {}};
    c.points = scan_points(lidar.scan(arena, t), lp.angle_min, lp.increment(), lp.range_min, lp.range_max);
    cases.push_back(std::move(c));
  }

  // Ours.
  const IcpParams ip;
  const ScanMatcher ours(arena, ip);
  Outcome o_ours;
  std::vector<double> t_ours;
  for (int r = 0; r < rounds; ++r) {
    Outcome o;
    const auto t0 = Clock::now();
    for (const Case& c : cases) {
      const IcpResult res = ours.match(c.points, c.guess);
      o.poses.push_back(res.pose);
      o.failed += !res.ok();
    }
    t_ours.push_back(since(t0));
    o_ours = std::move(o);
  }

  // PCL: the same wall samples as the target cloud (z = 0), built once.
  pcl::PointCloud<pcl::PointXYZ>::Ptr target(new pcl::PointCloud<pcl::PointXYZ>);
  for (const Segment& s : arena.walls()) {
    const Eigen::Vector2d d = s.b - s.a;
    const int m = std::max(1, static_cast<int>(std::ceil(d.norm() / kSampling)));
    for (int i = 0; i <= m; ++i) {
      const Eigen::Vector2d p = s.a + d * (static_cast<double>(i) / m);
      target->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f));
    }
  }
  // transformation_epsilon: PCL stops when the squared change of the transform falls below it.
  // 1e-8 is about our convergence step (1e-4 m); 1e-6 stops earlier.
  auto run_pcl = [&](double epsilon, std::vector<double>& times) {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setTransformationEstimation(pcl::registration::TransformationEstimation2D<pcl::PointXYZ, pcl::PointXYZ>::Ptr(
        new pcl::registration::TransformationEstimation2D<pcl::PointXYZ, pcl::PointXYZ>));
    icp.setInputTarget(target);
    icp.setMaxCorrespondenceDistance(ip.max_correspondence);
    icp.setMaximumIterations(ip.max_iterations);
    icp.setTransformationEpsilon(epsilon);
    icp.setEuclideanFitnessEpsilon(1e-10);
    Outcome out;
    pcl::PointCloud<pcl::PointXYZ> aligned;
    for (int r = 0; r < rounds; ++r) {
      Outcome o;
      const auto t0 = Clock::now();
      for (const Case& c : cases) {
        pcl::PointCloud<pcl::PointXYZ>::Ptr src(new pcl::PointCloud<pcl::PointXYZ>);
        src->reserve(c.points.size());
        for (const auto& p : c.points)
          src->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f));
        icp.setInputSource(src);
        Eigen::Matrix4f guess = Eigen::Matrix4f::Identity();
        const float cg = static_cast<float>(std::cos(c.guess.yaw)), sg = static_cast<float>(std::sin(c.guess.yaw));
        guess(0, 0) = cg, guess(0, 1) = -sg, guess(1, 0) = sg, guess(1, 1) = cg;
        guess(0, 3) = static_cast<float>(c.guess.x), guess(1, 3) = static_cast<float>(c.guess.y);
        icp.align(aligned, guess);
        const Eigen::Matrix4f T = icp.getFinalTransformation();
        o.poses.push_back(Pose2{T(0, 3), T(1, 3), std::atan2(T(1, 0), T(0, 0))});
        o.failed += !icp.hasConverged();
      }
      times.push_back(since(t0));
      out = std::move(o);
    }
    return out;
  };
  std::vector<double> t_pcl, t_pcl6;
  const Outcome o_pcl = run_pcl(1e-8, t_pcl), o_pcl6 = run_pcl(1e-6, t_pcl6);

  const Score s_ours = score(cases, o_ours), s_pcl = score(cases, o_pcl);
  const double r_ours = n / median(t_ours), r_pcl = n / median(t_pcl);
  std::printf(
      "bench-icp: %d scans in the default arena (720 beams, range sd 0.01 m), guesses off by N(0, 3 cm), N(0, 1.5 "
      "deg); median of %d rounds\n",
      n, rounds);
  std::printf("%-28s %10s %11s %10s %11s %10s %7s\n", "method", "scans/s", "pos_rmse_mm", "pos_max_mm", "yaw_rmse_deg",
              "yaw_max_deg", "failed");
  auto row = [](const char* name, double rate, const Score& s, int failed) {
    std::printf("%-28s %10.0f %11.3f %10.3f %11.4f %10.4f %7d\n", name, rate, 1e3 * s.pos_rmse, 1e3 * s.pos_max,
                s.yaw_rmse * 180 / M_PI, s.yaw_max * 180 / M_PI, failed);
  };
  row("adfield point-to-line", r_ours, s_ours, o_ours.failed);
  row("PCL ICP 2D, epsilon 1e-8", r_pcl, s_pcl, o_pcl.failed);
  const Score s_pcl6 = score(cases, o_pcl6);
  const double r_pcl6 = n / median(t_pcl6);
  row("PCL ICP 2D, epsilon 1e-6", r_pcl6, s_pcl6, o_pcl6.failed);
  std::printf("ratio adfield / PCL (1e-8): rate %.2fx, position RMSE %.3f, heading RMSE %.3f\n", r_ours / r_pcl,
              s_ours.pos_rmse / s_pcl.pos_rmse, s_ours.yaw_rmse / s_pcl.yaw_rmse);
  std::printf("ratio adfield / PCL (1e-6): rate %.2fx, position RMSE %.3f, heading RMSE %.3f\n", r_ours / r_pcl6,
              s_ours.pos_rmse / s_pcl6.pos_rmse, s_ours.yaw_rmse / s_pcl6.yaw_rmse);
  return 0;
}
