#include "hifi/simulated_formation.hpp"

#include <random>

#include "common/clock.hpp"
#include "common/errors.hpp"
#include "episode/episode.hpp"

namespace adfield {

void HifiParams::validate(const char* where) const {
  robot.validate(where);
  control.validate(where);
  odometry.validate(where);
  lidar.validate(where);
  icp.validate(where);
  require_in(where, "ticks", ticks, 1, 10000);  // control ticks per decision step
  require_finite(where, "start_yaw", start_yaw);
  require_finite_nonnegative(where, "wall-error", wall_error);
}

struct SimulatedFormation::Robot {
  DiffDrive drive;
  Odometry odometry;
  Lidar lidar;
  Localizer localizer;
  Pose2 initial;   ///< map -> odom at the start (the true start pose: the initial pose estimate)
  Pose2 estimate;  ///< map -> laser as the robot believes
  int status = 0;
};

SimulatedFormation::SimulatedFormation(const Arena& arena, const FormationParams& f, const HifiParams& p,
                                       std::uint64_t seed, ScanLog* log)
    : arena_(arena), f_(f), p_(p), seed_(seed), log_(log), matcher_(arena, p.icp) {
  p_.validate("high fidelity");
  // The world: the map's polygons with every vertex moved by N(0, wall_error) (a closed polygon
  // stays closed: its first and last vertex move together).
  std::mt19937_64 rng(derive_seed(seed, 99));
  std::normal_distribution<double> n(0.0, p_.wall_error);
  auto moved = [&](std::vector<Eigen::Vector2d> poly) {
    if (p_.wall_error > 0) {
      for (size_t i = 0; i + 1 < poly.size(); ++i) poly[i] += Eigen::Vector2d(n(rng), n(rng));
      poly.back() = poly.front();
    }
    return poly;
  };
  std::vector<std::vector<Eigen::Vector2d>> obstacles;
  for (const auto& o : arena.obstacles()) obstacles.push_back(moved(o));
  world_ = std::make_unique<Arena>(moved(arena.outline()), std::move(obstacles), arena.cell(),
                                   arena.name() + " (world)", "high fidelity: --wall-error " + fmt_num(p_.wall_error));
  if (log_) {
    log_->robots = 4;
    log_->beams = p_.lidar.beams;
    log_->angle_min = p_.lidar.angle_min;
    log_->angle_increment = p_.lidar.increment();
    log_->range_min = p_.lidar.range_min;
    log_->range_max = p_.lidar.range_max;
    log_->arena_toml = arena.to_toml();
    log_->arena_name = arena.name();
  }
}

SimulatedFormation::~SimulatedFormation() = default;

std::array<Eigen::Vector2d, 4> formation_positions(const Arena& arena, const FormationParams& f, Cell centre) {
  std::array<Eigen::Vector2d, 4> g;
  const auto cells = robot_cells(f, centre);
  for (size_t i = 0; i < 4; ++i) g[i] = Eigen::Vector2d(cells[i].row, cells[i].col) * arena.cell();
  return g;
}

std::string formation_blocked(const Arena& arena, const FormationParams& f, double clearance, Cell centre) {
  const auto g = formation_positions(arena, f, centre);
  for (size_t i = 0; i < 4; ++i)
    if (!arena.free(g[i], clearance))
      return "robot " + std::to_string(i) + " at (" + fmt_num(g[i].x()) + ", " + fmt_num(g[i].y()) +
             ") m would be inside a wall of " + arena.name() + " or within its radius " + fmt_num(clearance) +
             " m of one";
  return {};
}

std::string SimulatedFormation::blocked(Cell goal) const {
  return formation_blocked(arena_, f_, p_.robot.radius, goal);
}

void SimulatedFormation::scan_and_localise(Robot& r, size_t i) {
  auto t0 = Clock::now();
  std::vector<Disc> others;
  if (p_.robot_occlusion)
    for (size_t j = 0; j < robots_.size(); ++j)
      if (j != i) others.push_back(Disc{robots_[j]->drive.pose().position(), p_.robot.radius});
  std::vector<double> ranges = r.lidar.scan(*world_, r.drive.pose(), others);
  // The localiser reads what the log keeps (single precision), so a replay repeats it exactly.
  for (double& d : ranges) d = static_cast<double>(static_cast<float>(d));
  stats_.seconds_lidar += since(t0);
  ++stats_.scans;
  if (log_) {
    log_->time.push_back(time_);
    log_->robot.push_back(static_cast<int>(i));
    log_->ranges.insert(log_->ranges.end(), ranges.begin(), ranges.end());
    log_->odometry.push_back(r.odometry.pose());
    log_->truth.push_back(r.drive.pose());
  }
  if (p_.dead_reckoning) {
    r.estimate = r.initial * r.odometry.pose();
    r.status = -1;
    return;
  }
  t0 = Clock::now();
  const Localized loc = r.localizer.update(
      scan_points(ranges, p_.lidar.angle_min, p_.lidar.increment(), p_.lidar.range_min, p_.lidar.range_max),
      r.odometry.pose());
  stats_.seconds_icp += since(t0);
  r.estimate = loc.pose;
  r.status = static_cast<int>(loc.icp.status);
  if (loc.fallback) ++stats_.icp_failures;
  if (loc.icp.status == IcpStatus::poor_fit) ++stats_.poor_fit;
  if (loc.icp.points >= matcher_.params().min_points)
    stats_.lowest_fit_share = std::min(stats_.lowest_fit_share, loc.icp.fit_share);
}

FormationFix SimulatedFormation::place(Cell start) {
  const std::string why = blocked(start);
  if (!why.empty())
    throw ParameterError("start (" + std::to_string(start.row) + ", " + std::to_string(start.col) + "): " + why);
  const auto g = formation_positions(arena_, f_, start);
  robots_.clear();
  time_ = 0;
  steps_ = 0;
  if (log_) log_->initial.clear();
  for (size_t i = 0; i < 4; ++i) {
    const Pose2 pose{g[i].x(), g[i].y(), p_.start_yaw};
    if (log_) log_->initial.push_back(pose);
    const std::uint64_t s = derive_seed(seed_, 100 + i);
    robots_.push_back(std::unique_ptr<Robot>(
        new Robot{DiffDrive(p_.robot, pose), Odometry(p_.odometry, derive_seed(s, 1)),
                  Lidar(p_.lidar, derive_seed(s, 2)), Localizer(matcher_, pose), pose, pose, 0}));
  }
  // Every robot stands before any scans (each sees the others).
  for (size_t i = 0; i < 4; ++i) scan_and_localise(*robots_[i], i);
  return fix();
}

FormationFix SimulatedFormation::move(Cell goal) {
  const auto g = formation_positions(arena_, f_, goal);
  const double dt = p_.tick_s();
  for (int t = 0; t < p_.ticks; ++t) {
    time_ += dt;
    for (size_t i = 0; i < 4; ++i) {
      Robot& r = *robots_[i];
      const WheelCommand c = go_to_goal(r.estimate, g[i], p_.control, p_.robot);
      const WheelTravel w = r.drive.step(c.left, c.right, dt);
      r.odometry.update(w, p_.robot.wheel_base);
      scan_and_localise(r, i);
    }
  }
  for (size_t i = 0; i < 4; ++i)
    stats_.max_goal_miss = std::max(stats_.max_goal_miss, (robots_[i]->drive.pose().position() - g[i]).norm());
  ++steps_;
  if (progress_) progress_(steps_, stats_);
  return fix();
}

FormationFix SimulatedFormation::fix() const {
  FormationFix out;
  RobotPoses poses;
  const double c = arena_.cell();
  for (size_t i = 0; i < 4; ++i) {
    const Robot& r = *robots_[i];
    out.truth[i] = r.drive.pose().position() / c;
    out.estimate[i] = r.estimate.position() / c;
    const Pose2 odo = r.initial * r.odometry.pose();
    poses.truth[i] = {r.drive.pose().x, r.drive.pose().y, r.drive.pose().yaw};
    poses.odometry[i] = {odo.x, odo.y, odo.yaw};
    poses.localized[i] = {r.estimate.x, r.estimate.y, r.estimate.yaw};
    poses.status[i] = r.status;
  }
  out.poses = poses;
  return out;
}

}  // namespace adfield
