// bench-icp: this project's point-to-line ICP (lib/localization) against the PCL methods a user
// localising against walls would pick (bench/icp/pcl_anchors.hpp: point-to-point, point-to-plane
// with the planar 3-DOF warp, and PCL's loop with a 3-DOF point-to-line step), side by side on the
// same scans: N random poses in the default arena, one LiDAR scan each (720 beams, 0.01 m noise),
// and the same initial guess for all (the true pose disturbed by N(0, 3 cm) per axis and
// N(0, 1.5 deg)); once with the walls alone and once with three other robots around the scanner
// (the formation's neighbours 0.5 m away: returns the outlier gate must reject). Ours matches each
// point to the nearest wall as a segment; PCL's target is the walls sampled every 1 cm, each
// sample with its wall's normal. Prints per method scans/s (median of R rounds, one core), the
// errors, the scans that failed (ours: not usable; PCL: not converged or at the iteration cap)
// and those more than 5 mm off, and the ratios.
//
// OpenMP: Debian's PCL runs every FLANN nearest-neighbour query in a one-thread OpenMP region,
// and libgomp costs a futex system call per region: most of PCL's time, and more under load.
// This binary defines GOMP_parallel, which the dynamic linker binds PCL's calls to: a one-thread
// region runs its body directly (what libgomp computes too, bit for bit), any other goes to
// libgomp. PCL's rows are measured that way; the point-to-point row is repeated through libgomp
// to show the cost (one round).
//   bench-icp [SCANS=2000] [ROUNDS=3]
#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "../common/guard.hpp"
#include "common/clock.hpp"
#include "localization/icp.hpp"
#include "pcl_anchors.hpp"
#include "robots/lidar.hpp"

using namespace adfield;

namespace {
bool g_through_libgomp = false;
}

extern "C" void GOMP_parallel(void (*fn)(void*), void* data, unsigned num_threads, unsigned flags) {
  using Real = void (*)(void (*)(void*), void*, unsigned, unsigned);
  static const Real real = reinterpret_cast<Real>(dlsym(RTLD_NEXT, "GOMP_parallel"));
  if (num_threads == 1 && !g_through_libgomp) return fn(data);
  real(fn, data, num_threads, flags);
}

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
  int off5 = 0;  ///< more than 5 mm from the truth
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
    s.off5 += dp > 0.005;
  }
  s.pos_rmse = std::sqrt(s.pos_rmse / cases.size());
  s.yaw_rmse = std::sqrt(s.yaw_rmse / cases.size());
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// Runs one method over the cases rounds times: the last round's outcome and the median rate.
template <class F>
std::pair<Outcome, double> timed(const std::vector<Case>& cases, int rounds, F&& match) {
  Outcome out;
  std::vector<double> t;
  for (int r = 0; r < rounds; ++r) {
    Outcome o;
    const auto t0 = Clock::now();
    for (const Case& c : cases) match(c, o);
    t.push_back(since(t0));
    out = std::move(o);
  }
  return {out, static_cast<double>(cases.size()) / median(t)};
}

std::vector<Case> make_cases(const Arena& arena, int n, bool neighbours) {
  LidarParams lp;
  Lidar lidar(lp, 17);
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> ux(-0.3, 5.2), uyaw(-M_PI, M_PI);
  std::normal_distribution<double> dpos(0.0, 0.03), dyaw(0.0, 1.5 * M_PI / 180);
  std::mt19937_64 sides(29);  // its own generator: the same poses, guesses and noise with and without
  std::bernoulli_distribution flip(0.5);
  std::vector<Case> cases;
  while (static_cast<int>(cases.size()) < n) {
    const Pose2 t{ux(rng), ux(rng), uyaw(rng)};
    if (!arena.free(t.position(), 0.105)) continue;
    Case c{t, Pose2{t.x + dpos(rng), t.y + dpos(rng), wrap_angle(t.yaw + dyaw(rng))}, {}};
    std::vector<Disc> others;
    if (neighbours)  // the formation's square: the scanner at one corner, 0.5 m sides
      for (const Eigen::Vector2d& d : {Eigen::Vector2d(0.5, 0), Eigen::Vector2d(0, 0.5), Eigen::Vector2d(0.5, 0.5)}) {
        const Eigen::Vector2d p = t.position() + (flip(sides) ? d : Eigen::Vector2d(-d));
        if (arena.free(p, 0.105)) others.push_back({p, 0.105});
      }
    c.points = scan_points(lidar.scan(arena, t, others), lp.angle_min, lp.increment(), lp.range_min, lp.range_max);
    cases.push_back(std::move(c));
  }
  return cases;
}

/// The walls sampled every kSampling, each sample with its wall's unit normal.
pcl::PointCloud<bench::PN>::Ptr wall_samples(const Arena& arena) {
  pcl::PointCloud<bench::PN>::Ptr target(new pcl::PointCloud<bench::PN>);
  for (const Segment& s : arena.walls()) {
    const Eigen::Vector2d d = s.b - s.a;
    const Eigen::Vector2d nrm = Eigen::Vector2d(-d.y(), d.x()) / d.norm();
    const int m = std::max(1, static_cast<int>(std::ceil(d.norm() / kSampling)));
    for (int i = 0; i <= m; ++i) {
      const Eigen::Vector2d p = s.a + d * (static_cast<double>(i) / m);
      bench::PN q;
      q.x = static_cast<float>(p.x()), q.y = static_cast<float>(p.y()), q.z = 0.f;
      q.normal_x = static_cast<float>(nrm.x()), q.normal_y = static_cast<float>(nrm.y()), q.normal_z = 0.f;
      target->push_back(q);
    }
  }
  return target;
}

void print_row(const std::string& name, double rate, const Score& s, int failed) {
  std::printf("%-34s %9.0f %11.3f %10.3f %12.4f %11.4f %7d %6d\n", name.c_str(), rate, 1e3 * s.pos_rmse,
              1e3 * s.pos_max, s.yaw_rmse * 180 / M_PI, s.yaw_max * 180 / M_PI, failed, s.off5);
}

int bench_main(int argc, char** argv) {
  const int n = argc > 1 ? std::stoi(argv[1]) : 2000;
  const int rounds = argc > 2 ? std::stoi(argv[2]) : 3;
  const Arena arena = default_arena();
  const IcpParams ip;
  const ScanMatcher ours(arena, ip);
  const auto target = wall_samples(arena);
  std::printf(
      "bench-icp: %d scans in the default arena (720 beams, range sd 0.01 m), guesses off by N(0, 3 cm), N(0, 1.5 "
      "deg); median of %d rounds, one core; PCL's one-thread OpenMP regions run inline unless said\n",
      n, rounds);
  for (const bool crowded : {false, true}) {
    const std::vector<Case> cases = make_cases(arena, n, crowded);
    std::printf("\n%s\n%-34s %9s %11s %10s %12s %11s %7s %6s\n",
                crowded ? "with three neighbours' returns (outliers)" : "walls only", "method", "scans/s",
                "pos_rmse_mm", "pos_max_mm", "yaw_rmse_deg", "yaw_max_deg", "failed", ">5mm");
    // Ours, as icp-localize uses it: the pose when usable, else the guess (the fallback).
    std::vector<int> by_status(7, 0);
    const auto [o_ours, r_ours] = timed(cases, rounds, [&](const Case& c, Outcome& o) {
      const IcpResult res = ours.match(c.points, c.guess);
      o.poses.push_back(res.usable ? res.pose : c.guess);
      o.failed += !res.usable;
      if (!res.usable) ++by_status[static_cast<size_t>(res.status)];
    });
    const Score s_ours = score(cases, o_ours);
    print_row("adfield point-to-line", r_ours, s_ours, o_ours.failed);
    for (size_t k = 0; k < by_status.size(); ++k)
      if (by_status[k] > 0)
        std::printf("  not usable: %d %s (each of %d rounds)\n", by_status[k] / rounds,
                    icp_status_name(static_cast<IcpStatus>(k)), rounds);
    double best_rate = 0;
    std::string best;
    for (const bench::Anchor a :
         {bench::Anchor::point_to_point, bench::Anchor::point_to_plane, bench::Anchor::point_to_line}) {
      auto icp = bench::make_anchor(a, target, ip.max_correspondence, ip.max_iterations);
      pcl::PointCloud<bench::PN> aligned;
      auto run = [&](const Case& c, Outcome& o) {
        pcl::PointCloud<bench::PN>::Ptr src(new pcl::PointCloud<bench::PN>);
        src->reserve(c.points.size());
        for (const auto& p : c.points) {
          bench::PN q;
          q.x = static_cast<float>(p.x()), q.y = static_cast<float>(p.y()), q.z = 0.f;
          q.normal_x = q.normal_y = q.normal_z = 0.f;
          src->push_back(q);
        }
        icp->setInputSource(src);
        Eigen::Matrix4f guess = Eigen::Matrix4f::Identity();
        const float cg = static_cast<float>(std::cos(c.guess.yaw)), sg = static_cast<float>(std::sin(c.guess.yaw));
        guess(0, 0) = cg, guess(0, 1) = -sg, guess(1, 0) = sg, guess(1, 1) = cg;
        guess(0, 3) = static_cast<float>(c.guess.x), guess(1, 3) = static_cast<float>(c.guess.y);
        icp->align(aligned, guess);
        const Eigen::Matrix4f T = icp->getFinalTransformation();
        o.poses.push_back(Pose2{T(0, 3), T(1, 3), std::atan2(T(1, 0), T(0, 0))});
        // PCL calls a match at the cap converged: counted as failed here, as ours would be.
        const auto state = icp->getConvergeCriteria()->getConvergenceState();
        o.failed += !icp->hasConverged() ||
                    state == pcl::registration::DefaultConvergenceCriteria<float>::CONVERGENCE_CRITERIA_ITERATIONS;
      };
      const auto [o, rate] = timed(cases, rounds, run);
      const Score s = score(cases, o);
      print_row(bench::anchor_name(a), rate, s, o.failed);
      std::printf("  ratio adfield / this: rate %.2fx, position RMSE %.3f, heading RMSE %.3f\n", r_ours / rate,
                  s_ours.pos_rmse / s.pos_rmse, s_ours.yaw_rmse / s.yaw_rmse);
      if (rate > best_rate) best_rate = rate, best = bench::anchor_name(a);
      if (a == bench::Anchor::point_to_point && !crowded) {
        g_through_libgomp = true;  // one round: at its rate three take minutes
        const auto [o2, rate2] = timed(cases, 1, run);
        g_through_libgomp = false;
        print_row(std::string(bench::anchor_name(a)) + ", libgomp", rate2, score(cases, o2), o2.failed);
        std::printf("  libgomp's one-thread regions cost this anchor %.1fx its rate\n", rate / rate2);
      }
    }
    std::printf("ratio adfield / the fastest PCL anchor (%s): %.2fx\n", best.c_str(), r_ours / best_rate);
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  return adfield::bench::guarded("bench-icp", [&] { return bench_main(argc, argv); });
}
