#pragma once
// The high-fidelity formation: four differential-drive robots in an arena, each with its own
// go-to-goal controller, wheel odometry, LiDAR and scan-to-map ICP. Each decision step the
// planner's centre goal becomes four formation goals; the robots drive for `ticks` control ticks
// (one LiDAR scan per robot per tick), steering by their localised poses. The episode loop senses
// the field at the true positions and is fed the localised ones (DESIGN, "High fidelity").
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "hifi/scan_log.hpp"
#include "localization/localizer.hpp"
#include "robots/diffdrive.hpp"
#include "robots/lidar.hpp"
#include "sensing/mobility.hpp"

namespace adfield {

struct HifiParams {
  DiffDriveParams robot;
  GoToGoalParams control;
  OdometryParams odometry;
  LidarParams lidar;
  IcpParams icp;
  int ticks = 10;               ///< control ticks (LiDAR scans) per decision step, at lidar.rate
  bool dead_reckoning = false;  ///< feed the odometry, not ICP, to the controllers and the episode
  double start_yaw = 0.0;       ///< rad, every robot's heading at the start
  bool robot_occlusion = true;  ///< the other robots (discs of robot.radius) stop the beams
  double wall_error = 0.0;      ///< m: the real walls' vertices are off the map's by N(0, this) per axis

  void validate(const char* where) const;
  double tick_s() const { return 1.0 / lidar.rate; }
};

/// What the simulator did, for progress and the closing figures.
struct HifiStats {
  long long scans = 0, icp_failures = 0;
  long long poor_fit = 0;         ///< of the failures: ICP converged, but few beams near a wall (a wrong map?)
  double lowest_fit_share = 1.0;  ///< the lowest share of beams near a wall of a tried match
  double seconds_icp = 0, seconds_lidar = 0;
  double max_goal_miss = 0;  ///< m: largest distance of a robot from its goal at the end of a step
};

/// The robots' positions (map frame, metres) when the formation is centred at the cell.
std::array<Eigen::Vector2d, 4> formation_positions(const Arena& arena, const FormationParams& f, Cell centre);
/// Why the formation centred at the cell cannot stand there (a robot inside a wall, or nearer one
/// than clearance), or empty.
std::string formation_blocked(const Arena& arena, const FormationParams& f, double clearance, Cell centre);

class SimulatedFormation : public Mobility {
 public:
  /// log: where every scan goes (nullptr: none kept).
  SimulatedFormation(const Arena& arena, const FormationParams& f, const HifiParams& p, std::uint64_t seed,
                     ScanLog* log);
  ~SimulatedFormation() override;
  FormationFix place(Cell start) override;
  FormationFix move(Cell goal) override;
  std::string blocked(Cell goal) const override;
  const HifiStats& stats() const { return stats_; }
  /// Called after every decision step with its number (1, 2, ...) and the running statistics.
  void set_progress(std::function<void(int, const HifiStats&)> fn) { progress_ = std::move(fn); }

 private:
  struct Robot;
  FormationFix fix() const;
  void scan_and_localise(Robot& r, size_t i);

  const Arena& arena_;            ///< the map: goals, ICP
  std::unique_ptr<Arena> world_;  ///< the walls the LiDAR sees (the map's, moved by wall_error)
  FormationParams f_;
  HifiParams p_;
  std::uint64_t seed_;
  ScanLog* log_;
  ScanMatcher matcher_;
  std::vector<std::unique_ptr<Robot>> robots_;
  double time_ = 0;
  int steps_ = 0;
  HifiStats stats_;
  std::function<void(int, const HifiStats&)> progress_;
};

}  // namespace adfield
