#include "hifi/scan_log.hpp"

#include <cmath>
#include <limits>

#include "common/errors.hpp"
#include "io/h5.hpp"

namespace adfield {

std::vector<double> ScanLog::ranges_of(size_t i) const {
  const size_t b = static_cast<size_t>(beams);
  return std::vector<double>(ranges.begin() + static_cast<std::ptrdiff_t>(i * b),
                             ranges.begin() + static_cast<std::ptrdiff_t>((i + 1) * b));
}

void ScanLog::check(const std::string& where) const {
  const size_t n = scans();
  auto bad = [&](const std::string& what) { throw InputError(where + ": " + what); };
  if (robots < 1) bad("no robots (attribute robots must be >= 1)");
  if (beams < 3) bad("scans need at least 3 beams (got " + std::to_string(beams) + ")");
  if (!(std::isfinite(angle_min) && std::isfinite(angle_increment) && angle_increment > 0))
    bad("angle_min and angle_increment must be finite, the increment > 0");
  if (!(std::isfinite(range_min) && std::isfinite(range_max) && range_min >= 0 && range_max > range_min))
    bad("range_min and range_max must be finite with 0 <= range_min < range_max");
  if (n == 0) bad("no scans");
  auto same = [&](size_t got, size_t want, const std::string& name, const std::string& shape) {
    if (got != want)
      bad("mismatched lengths: " + name + " has " + std::to_string(got) + " rows, time has " + std::to_string(n) +
          " (" + shape + ")");
  };
  same(robot.size(), n, "robot", "one per scan");
  same(ranges.size() / static_cast<size_t>(beams), n, "ranges", "scans x beams");
  if (ranges.size() % static_cast<size_t>(beams) != 0) bad("ranges is not scans x beams");
  same(odometry.size(), n, "odometry", "one pose per scan");
  if (!truth.empty()) same(truth.size(), n, "true_pose", "one pose per scan");
  if (initial.size() != static_cast<size_t>(robots))
    bad("initial_pose has " + std::to_string(initial.size()) + " rows for " + std::to_string(robots) + " robots");
  std::vector<double> last(static_cast<size_t>(robots), -INFINITY);
  for (size_t i = 0; i < n; ++i) {
    if (robot[i] < 0 || robot[i] >= robots)
      bad("scan " + std::to_string(i) + ": robot " + std::to_string(robot[i]) + " is not in 0.." +
          std::to_string(robots - 1));
    if (!std::isfinite(time[i])) bad("scan " + std::to_string(i) + ": time is not finite");
    double& l = last[static_cast<size_t>(robot[i])];
    if (time[i] < l) bad("scan " + std::to_string(i) + ": time goes backwards for robot " + std::to_string(robot[i]));
    l = time[i];
    const Pose2& o = odometry[i];
    if (!(std::isfinite(o.x) && std::isfinite(o.y) && std::isfinite(o.yaw)))
      bad("scan " + std::to_string(i) + ": odometry is not finite");
  }
  for (const Pose2& p : initial)
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw))) bad("initial_pose is not finite");
}

H5::DataSet write_poses(H5::Group& g, const std::string& name, const std::vector<Pose2>& poses,
                        const std::string& frame) {
  std::vector<double> v;
  v.reserve(3 * poses.size());
  for (const Pose2& q : poses) v.insert(v.end(), {q.x, q.y, q.yaw});
  H5::DataSet d = io::write_doubles(g, name, v.data(), {poses.size(), 3}, "m, m, rad");
  if (!frame.empty()) io::set_attr(d, "frame", frame);
  return d;
}

std::vector<Pose2> read_poses(const io::InFile& in, const std::string& name) {
  std::vector<hsize_t> dims;
  const std::vector<double> v = in.read_doubles(name, dims, 2);
  if (dims[1] != 3) throw InputError(in.path() + ": " + name + " must be N x 3 (x, y, yaw)");
  std::vector<Pose2> out(dims[0]);
  for (size_t i = 0; i < out.size(); ++i) out[i] = Pose2{v[3 * i], v[3 * i + 1], v[3 * i + 2]};
  return out;
}

void write_scan_log(const std::string& path, const ScanLog& log, const std::string& tool, const std::string& options) {
  log.check(path);
  io::OutFile out(path, kScanLogSchema, kScanLogSchemaVersion, tool);
  H5::Group& root = out.root();
  io::set_attr(root, "robots", log.robots);
  io::set_attr(root, "beams", log.beams);
  io::set_attr(root, "angle_min", log.angle_min);
  io::set_attr(root, "angle_increment", log.angle_increment);
  io::set_attr(root, "range_min", log.range_min);
  io::set_attr(root, "range_max", log.range_max);
  io::set_attr(root, "options", options);
  io::set_attr(root, "arena_name", log.arena_name);
  io::set_attr(root, "arena", log.arena_toml);
  const hsize_t n = log.scans();
  io::write_doubles(root, "time", log.time.data(), {n}, "s");
  std::vector<long long> r(log.robot.begin(), log.robot.end());
  io::write_ints(root, "robot", r.data(), {n}, "robot index");
  H5::DataSet rd = io::write_floats(root, "ranges", log.ranges.data(), {n, static_cast<hsize_t>(log.beams)}, "m");
  io::set_attr(rd, "invalid", "+inf: no return within range_max, -inf: nearer than range_min, NaN: invalid");
  write_poses(root, "odometry", log.odometry, "odom -> laser, each robot's own odom frame");
  write_poses(root, "initial_pose", log.initial, "map -> odom of each robot at its first scan");
  if (!log.truth.empty()) write_poses(root, "true_pose", log.truth, "map -> laser");
  out.commit();
}

ScanLog read_scan_log(const std::string& path) {
  io::InFile in(path, kScanLogSchema, kScanLogSchemaVersion);
  ScanLog log;
  log.robots = in.attr_int("robots", 0, std::numeric_limits<int>::max());
  log.beams = in.attr_int("beams", 0, std::numeric_limits<int>::max());
  log.angle_min = in.attr_double("angle_min");
  log.angle_increment = in.attr_double("angle_increment");
  log.range_min = in.attr_double("range_min");
  log.range_max = in.attr_double("range_max");
  if (in.has_attr("arena")) log.arena_toml = in.attr_string("arena");
  if (in.has_attr("arena_name")) log.arena_name = in.attr_string("arena_name");
  std::vector<hsize_t> dims;
  log.time = in.read_doubles("time", dims, 1);
  const auto r = in.read_ints("robot", dims, 1, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
  log.robot.assign(r.begin(), r.end());
  log.ranges = in.read_floats("ranges", dims, 2);
  if (log.beams >= 1 && dims[1] != static_cast<hsize_t>(log.beams))
    throw InputError(path + ": ranges has " + std::to_string(dims[1]) + " beams per scan, the attribute beams says " +
                     std::to_string(log.beams));
  log.odometry = read_poses(in, "odometry");
  log.initial = read_poses(in, "initial_pose");
  if (in.has_dataset("true_pose")) log.truth = read_poses(in, "true_pose");
  log.check(path);
  return log;
}

}  // namespace adfield
