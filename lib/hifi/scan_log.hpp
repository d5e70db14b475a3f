#pragma once
// Scan logs (schema "adfield.scanlog", docs/hdf5.md): every LiDAR scan of every robot with its
// time, the odometry at that time and, from the simulator, the true pose. A real robot's log
// converts to it directly (docs/hifi.md shows how).
#include <string>
#include <vector>

#include "io/h5.hpp"
#include "robots/lidar.hpp"
#include "robots/pose.hpp"

namespace adfield {

inline constexpr const char* kScanLogSchema = "adfield.scanlog";
inline constexpr int kScanLogSchemaVersion = 1;

struct ScanLog {
  int robots = 0;
  int beams = 0;
  double angle_min = 0, angle_increment = 0, range_min = 0, range_max = 0;
  std::vector<double> time;     ///< s, per scan
  std::vector<int> robot;       ///< which robot, 0..robots-1
  std::vector<float> ranges;    ///< scans x beams, m; +inf: no return, -inf: too near, NaN: invalid
  std::vector<Pose2> odometry;  ///< odom -> laser at the scan (each robot's own odom frame)
  std::vector<Pose2> truth;     ///< map -> laser at the scan; empty when unknown
  std::vector<Pose2> initial;   ///< per robot: map -> odom at the start (the initial pose estimate)
  std::string arena_toml;       ///< the arena the log was made in (empty when none)
  std::string arena_name;

  size_t scans() const { return time.size(); }
  /// Ranges of scan i as doubles.
  std::vector<double> ranges_of(size_t i) const;
  /// Throws InputError "<where>: ..." when the lengths or values do not fit together.
  void check(const std::string& where) const;
};

/// Poses as an N x 3 dataset (x, y, yaw; units "m, m, rad"), with a `frame` attribute when given.
H5::DataSet write_poses(H5::Group& g, const std::string& name, const std::vector<Pose2>& poses,
                        const std::string& frame = "");
/// Reads an N x 3 dataset of poses; InputError naming the file unless it is N x 3.
std::vector<Pose2> read_poses(const io::InFile& in, const std::string& name);

void write_scan_log(const std::string& path, const ScanLog& log, const std::string& tool, const std::string& options);
/// Reads and checks a scan log; InputError names the file and what is wrong.
ScanLog read_scan_log(const std::string& path);

}  // namespace adfield
