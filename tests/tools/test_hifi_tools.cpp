// diffdrive-sim and icp-localize end to end: a short field-1 run in high fidelity against the
// low-fidelity run from the same start, its scan log replayed exactly, ICP against odometry, and
// the bad-input corpus of both (hand-edited scan logs and arenas among them).
#include <catch2/catch.hpp>

#include <tuple>

#include <cmath>
#include <fstream>
#include <sstream>

#include "episode/episode_file.hpp"
#include "hifi/scan_log.hpp"
#include "io/h5.hpp"
#include "localization/icp.hpp"
#include "rejected.hpp"
#include "robots/arena.hpp"
#include "run.hpp"

using namespace adfield;

namespace {
const std::string kConfigs = std::string(ADFIELD_SOURCE_DIR) + "/configs/";

struct Run {
  std::string dir, field, episode, log, lofi;
};

// One short high-fidelity run (and the low-fidelity one from the same start), made once.
const Run& hifi_run() {
  static const Run r = [] {
    Run x;
    x.dir = fresh_dir("hifi_run");
    x.field = x.dir + "/field-1.h5";
    REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-1.toml --steps 60 -o " + x.field).status == 0);
    x.episode = x.dir + "/hi.h5";
    x.log = x.dir + "/scans.h5";
    const std::string common = "-q -f " + x.field + " --planner lawnmower --start 30,30 --seed 4 --save-every 20 ";
    const RunResult hi = run_tool("diffdrive-sim", common + "-o " + x.episode + " --scan-log " + x.log);
    INFO(hi.stderr_text);
    REQUIRE(hi.status == 0);
    x.lofi = x.dir + "/lo.h5";
    REQUIRE(run_tool("episode-run", common + "-o " + x.lofi).status == 0);
    return x;
  }();
  return r;
}

std::string numbered(const std::string& out, int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "-%03d.h5", i);
  return out.substr(0, out.size() - 3) + buf;
}

std::vector<double> read(const std::string& path, const std::string& schema, int version, const std::string& name,
                         std::vector<hsize_t>& dims) {
  io::InFile in(path, schema, version);
  return in.read_doubles(name, dims);
}

/// Writes a scan log from its parts as given, unchecked (to make bad ones).
void write_raw_log(const std::string& path, const ScanLog& log, bool with_arena = true) {
  io::OutFile out(path, kScanLogSchema, kScanLogSchemaVersion, "test");
  H5::Group& g = out.root();
  io::set_attr(g, "robots", log.robots);
  io::set_attr(g, "beams", log.beams);
  io::set_attr(g, "angle_min", log.angle_min);
  io::set_attr(g, "angle_increment", log.angle_increment);
  io::set_attr(g, "range_min", log.range_min);
  io::set_attr(g, "range_max", log.range_max);
  if (with_arena) io::set_attr(g, "arena", log.arena_toml);
  io::write_doubles(g, "time", log.time.data(), {log.time.size()}, "s");
  std::vector<long long> rb(log.robot.begin(), log.robot.end());
  io::write_ints(g, "robot", rb.data(), {rb.size()}, "");
  io::write_floats(g, "ranges", log.ranges.data(),
                   {log.ranges.size() / static_cast<size_t>(log.beams), static_cast<hsize_t>(log.beams)}, "m");
  write_poses(g, "odometry", log.odometry);
  write_poses(g, "initial_pose", log.initial);
  if (!log.truth.empty()) write_poses(g, "true_pose", log.truth);
  out.commit();
}
}  // namespace

TEST_CASE("diffdrive-sim runs the planner on simulated robots and matches the grid run", "[tools]") {
  const Run& r = hifi_run();
  const EpisodeSummary hi = read_episode_summary(r.episode), lo = read_episode_summary(r.lofi);
  CHECK(hi.steps == 61);
  CHECK(hi.end_reason == "t_max");
  std::vector<hsize_t> dims;
  const auto t = read(r.episode, kEpisodeSchema, kEpisodeSchemaVersion, "robots/true_pose", dims);
  REQUIRE(dims == std::vector<hsize_t>{61, 4, 3});
  const auto l = read(r.episode, kEpisodeSchema, kEpisodeSchemaVersion, "robots/localized_pose", dims);
  const auto o = read(r.episode, kEpisodeSchema, kEpisodeSchemaVersion, "robots/odometry_pose", dims);
  double e_loc = 0, e_odo = 0;
  for (size_t i = 0; i < t.size(); i += 3) {
    e_loc = std::max(e_loc, std::hypot(l[i] - t[i], l[i + 1] - t[i + 1]));
    e_odo = std::max(e_odo, std::hypot(o[i] - t[i], o[i + 1] - t[i + 1]));
  }
  CHECK(e_loc < 0.005);
  CHECK(e_odo > 4 * e_loc);
  // The lawnmower is deterministic and the robots keep up with its goals: the grid's centre path,
  // at most one step late (the first move starts with a turn in place), and a map error within
  // 25 % of the grid's.
  const auto ch = read(r.episode, kEpisodeSchema, kEpisodeSchemaVersion, "centre_cells", dims);
  const auto cl = read(r.lofi, kEpisodeSchema, kEpisodeSchemaVersion, "centre_cells", dims);
  REQUIRE(ch.size() == cl.size());
  int late = 0;
  for (size_t k = 0; k < ch.size() / 2; ++k) {
    const bool now = ch[2 * k] == cl[2 * k] && ch[2 * k + 1] == cl[2 * k + 1];
    const bool before = k > 0 && ch[2 * k] == cl[2 * k - 2] && ch[2 * k + 1] == cl[2 * k - 1];
    CHECK((now || before));
    late += !now;
  }
  CHECK(late < 61);
  CHECK(std::abs(hi.e_map_norm.back() - lo.e_map_norm.back()) < 0.25 * lo.e_map_norm.back());
  // recon-eval reads it like any episode.
  CHECK(run_tool("recon-eval", "-q " + r.episode).status == 0);
  // Same seed, same bytes (the scan log too).
  const std::string d = fresh_dir("hifi_repeat");
  const std::string cmd = "-q -f " + r.field + " --planner random --start 40,40 --seed 9 --steps 20 -o " + d +
                          "/a.h5 --scan-log " + d + "/s.h5";
  REQUIRE(run_tool("diffdrive-sim", cmd).status == 0);
  REQUIRE(std::rename((d + "/a.h5").c_str(), (d + "/a1.h5").c_str()) == 0);
  REQUIRE(std::rename((d + "/s.h5").c_str(), (d + "/s1.h5").c_str()) == 0);
  REQUIRE(run_tool("diffdrive-sim", cmd).status == 0);
  CHECK(std::system(("cmp -s " + d + "/a1.h5 " + d + "/a.h5").c_str()) == 0);
  CHECK(std::system(("cmp -s " + d + "/s1.h5 " + d + "/s.h5").c_str()) == 0);
}

TEST_CASE("diffdrive-sim stops at walls and draws random starts clear of them", "[tools]") {
  const Run& r = hifi_run();
  const std::string d = fresh_dir("hifi_walls");
  const std::string notch = " --arena " + kConfigs + "arena-notch.toml --recon insert -q -f " + r.field;
  // From beside the notch a random walk soon sends a robot towards its wall: the episode ends
  // there with -R_max, like leaving the grid.
  REQUIRE(run_tool("diffdrive-sim", "--planner random --start 66,38 --seed 1 --steps 40" + notch + " -o " + d + "/w.h5")
              .status == 0);
  const EpisodeSummary w = read_episode_summary(d + "/w.h5");
  CHECK(w.end_reason == "wall");
  CHECK(w.steps < 41);
  CHECK(w.episode_return < -900);
  // Random starts skip those inside the notch; where the arena leaves the field free they are
  // episode-run's.
  REQUIRE(run_tool("diffdrive-sim", "--planner lawnmower --starts 8 --seed 5 --steps 2" + notch + " -o " + d + "/n.h5")
              .status == 0);
  const Arena arena = read_arena_file(kConfigs + "arena-notch.toml");
  for (int i = 0; i < 8; ++i) {
    const EpisodeSummary e = read_episode_summary(numbered(d + "/n.h5", i));
    for (int dr : {-5, 5})
      for (int dc : {-5, 5})
        CHECK(arena.free(Eigen::Vector2d(e.start.row + dr, e.start.col + dc) * arena.cell(), 0.105));
  }
  REQUIRE(run_tool("diffdrive-sim", "--planner lawnmower --starts 3 --seed 5 --steps 2 --recon insert -q -f " +
                                        r.field + " -o " + d + "/a.h5")
              .status == 0);
  REQUIRE(run_tool("episode-run", "--planner lawnmower --starts 3 --seed 5 --steps 2 --recon insert -q -f " + r.field +
                                      " -o " + d + "/b.h5")
              .status == 0);
  for (int i = 0; i < 3; ++i) {
    const Cell a = read_episode_summary(numbered(d + "/a.h5", i)).start,
               b = read_episode_summary(numbered(d + "/b.h5", i)).start;
    CHECK((a.row == b.row && a.col == b.col));
  }
}

TEST_CASE("icp-localize replays a scan log exactly and beats odometry", "[tools]") {
  const Run& r = hifi_run();
  const std::string out = r.dir + "/loc.h5";
  const RunResult res = run_tool("icp-localize", "-q -l " + r.log + " -o " + out);
  INFO(res.stderr_text);
  REQUIRE(res.status == 0);
  // The table: ICP's position RMSE in mm, odometry's far larger.
  std::istringstream table(res.stdout_text);
  std::string line;
  double icp_rmse = NAN, odo_rmse = NAN;
  while (std::getline(table, line)) {
    std::istringstream row(line);
    std::string name;
    int poses = 0;
    double rmse = 0;
    row >> name >> poses >> rmse;
    if (name == "icp") icp_rmse = rmse;
    if (name == "odometry") odo_rmse = rmse;
  }
  CHECK(icp_rmse < 0.003);
  CHECK(odo_rmse > 5 * icp_rmse);
  // The replay repeats the simulator's localisation: the pose after each step's last scan.
  std::vector<hsize_t> dims;
  const auto pose = read(out, "adfield.localization", 1, "pose", dims);
  const size_t n = dims[0];
  CHECK(n == 4 * (1 + 60 * 10));
  const auto lp = read(r.episode, kEpisodeSchema, kEpisodeSchemaVersion, "robots/localized_pose", dims);
  io::InFile in(out, "adfield.localization", 1);
  const auto robot = in.read_ints("robot", dims, 1);
  const auto status = in.read_ints("status", dims, 1);
  std::vector<std::vector<size_t>> per(4);
  for (size_t i = 0; i < n; ++i) per[static_cast<size_t>(robot[i])].push_back(i);
  for (size_t k = 0; k <= 60; k += 15)
    for (size_t j = 0; j < 4; ++j) {
      const size_t i = per[j][10 * k];
      CHECK(pose[3 * i] == lp[12 * k + 3 * j]);
      CHECK(pose[3 * i + 2] == lp[12 * k + 3 * j + 2]);
    }
  for (long long s : status) CHECK(s == 0);
}

TEST_CASE("icp-localize notices a wrong map without true poses", "[tools]") {
  // The log was recorded in the default arena; replayed against the notch arena ICP converged on
  // almost every scan, centimetres off, and nothing said so. The fit share (beams within 5 cm of a
  // wall) drops from about 0.8 to below 0.3: every such scan is poor_fit and falls back.
  const Run& r = hifi_run();
  for (const bool wrong : {false, true}) {
    const std::string out = r.dir + (wrong ? "/wrong-loc.h5" : "/right-loc.h5");
    const RunResult res = run_tool(
        "icp-localize", "-l " + r.log + " -o " + out + (wrong ? " --arena " + kConfigs + "arena-notch.toml" : ""));
    INFO(res.stderr_text);
    REQUIRE(res.status == 0);
    CHECK(res.stderr_text.find("match quality: fit share") != std::string::npos);
    CHECK((res.stderr_text.find("fit the map poorly") != std::string::npos) == wrong);
    io::InFile in(out, "adfield.localization", 1);
    std::vector<hsize_t> dims;
    const auto fit = in.read_doubles("fit_share", dims, 1);
    const auto status = in.read_ints("status", dims, 1);
    size_t poor = 0;
    for (size_t i = 0; i < fit.size(); ++i) {
      CHECK((wrong ? fit[i] < 0.5 : fit[i] > 0.7));
      poor += status[i] == static_cast<long long>(IcpStatus::poor_fit);
    }
    CHECK((wrong ? poor > fit.size() / 2 : poor == 0));
    CHECK(in.attr_int("poor_fit") == static_cast<long long>(poor));
  }
}

TEST_CASE("icp-localize flags a scan without valid beams and falls back to odometry", "[tools]") {
  const Run& r = hifi_run();
  ScanLog log = read_scan_log(r.log);
  const size_t bad = 200;
  for (int b = 0; b < log.beams; ++b)
    log.ranges[bad * static_cast<size_t>(log.beams) + static_cast<size_t>(b)] = INFINITY;
  const std::string path = r.dir + "/no-beams.h5", out = r.dir + "/no-beams-loc.h5";
  write_raw_log(path, log);
  REQUIRE(run_tool("icp-localize", "-q -l " + path + " -o " + out).status == 0);
  io::InFile in(out, "adfield.localization", 1);
  std::vector<hsize_t> dims;
  const auto status = in.read_ints("status", dims, 1);
  const auto fallback = in.read_ints("fallback", dims, 1);
  const auto pose = in.read_doubles("pose", dims, 2);
  const auto mo = in.read_doubles("map_to_odom", dims, 2);
  CHECK(status[bad] == 1);  // too_few_points
  CHECK(fallback[bad] == 1);
  CHECK(fallback[bad - 4] == 0);
  // Its pose is the odometry through the robot's last map -> odom.
  const Pose2 m{mo[3 * (bad - 4)], mo[3 * (bad - 4) + 1], mo[3 * (bad - 4) + 2]};
  const Pose2 expect = m * log.odometry[bad];
  CHECK(std::abs(pose[3 * bad] - expect.x) < 1e-12);
  CHECK(std::abs(pose[3 * bad + 1] - expect.y) < 1e-12);
}

TEST_CASE("diffdrive-sim and icp-localize reject bad input with one line and no output", "[tools]") {
  const Run& r = hifi_run();
  const std::string d = fresh_dir("hifi_bad");
  std::ofstream(d + "/open.toml") << "outline = [[0, 0], [6, 0], [6, 6], [0, 6]]\n";
  std::ofstream(d + "/cross.toml") << "outline = [[0, 0], [6, 6], [6, 0], [0, 6], [0, 0]]\n";
  std::ofstream(d + "/key.toml") << "outline = [[0, 0], [6, 0], [6, 6], [0, 6], [0, 0]]\nwall = 1\n";
  // The notch arena with a box whose vertices are all inside the outline but whose east edge
  // crosses the notch (was accepted).
  std::ofstream(d + "/notch-box.toml")
      << "outline = [[-0.6, -0.5], [5.6, -0.6], [5.5, 2.0], [3.6, 2.3], [3.7, 3.1], [5.5, 3.2], [5.5, 5.5],\n"
         "           [-0.5, 5.6], [-0.6, -0.5]]\n[[obstacle]]\n"
         "points = [[3.0, 2.0], [5.3, 1.8], [5.3, 3.5], [3.0, 3.5], [3.0, 2.0]]\n";
  ScanLog log = read_scan_log(r.log);
  // Hand-edited logs: one odometry row short; a robot index out of range; no arena.
  ScanLog shorter = log;
  shorter.odometry.pop_back();
  write_raw_log(d + "/short.h5", shorter);
  ScanLog bad_robot = log;
  bad_robot.robot[7] = 9;
  write_raw_log(d + "/robot.h5", bad_robot);
  ScanLog fewer_ranges = log;
  fewer_ranges.ranges.resize(fewer_ranges.ranges.size() - static_cast<size_t>(log.beams));
  write_raw_log(d + "/ranges.h5", fewer_ranges);
  write_raw_log(d + "/no-arena.h5", log, false);
  // Counts beyond 32 bits: read through an int, 2^32 + 4 robots and 2^32 + 720 beams were 4 and 720.
  for (const auto& [file, name, value] :
       {std::tuple<const char*, const char*, long long>{"/robots-wide.h5", "robots", (1LL << 32) + 4},
        {"/beams-wide.h5", "beams", (1LL << 32) + 720}}) {
    write_raw_log(d + file, log);
    H5::H5File f(d + file, H5F_ACC_RDWR);
    H5::Group root = f.openGroup("/");
    io::set_attr(root, name, value);
  }
  const std::string sim = "-q -f " + r.field + " --planner lawnmower --start 30,30 ";
  const BadInput cases[] = {
      {"diffdrive-sim", sim + "--arena " + d + "/open.toml", 3, "not a closed polygon"},
      {"diffdrive-sim", sim + "--arena " + d + "/cross.toml", 3, "cross"},
      {"diffdrive-sim", sim + "--arena " + d + "/key.toml", 3, "unknown key 'wall'"},
      {"diffdrive-sim", sim + "--arena " + d + "/notch-box.toml", 3, "notch-box.toml:4: obstacle 1: edge 2 meets edge"},
      {"diffdrive-sim", sim + "--arena " + d + "/none.toml", 3, "none.toml"},
      {"diffdrive-sim", sim + "--arena " + d, 3, "is a directory, not an arena file"},
      {"diffdrive-sim",
       "-q -f " + r.field + " --planner lawnmower --start 80,50 --arena " + kConfigs + "arena-notch.toml", 4,
       "inside a wall"},
      {"diffdrive-sim", sim + "--ticks 0", 4, "ticks"},
      {"diffdrive-sim", sim + "--steps 0", 4, "diffdrive-sim: --steps: must be >= 1 (got 0)"},
      {"diffdrive-sim", sim + "--seed -1", 4, "diffdrive-sim: --seed: must be >= 0 (got -1)"},
      {"diffdrive-sim", sim + "--odometry-alpha 0.1,0.2", 2, "--odometry-alpha"},
      {"diffdrive-sim", sim + "--odometry-alpha 0.1,0.2,nan,0", 4,
       "diffdrive-sim: --odometry-alpha: must be finite and >= 0 (got nan)"},
      {"diffdrive-sim", sim + "--lidar-range 6,0.1", 4,
       "diffdrive-sim: --lidar-range: MAX must exceed MIN (got 6,0.1)"},
      {"diffdrive-sim", sim + "--lidar-beams 2", 4, "beams"},
      {"diffdrive-sim", sim + "--wheel-scale 0,1", 4, "diffdrive-sim: --wheel-scale: must be finite and > 0 (got 0)"},
      {"diffdrive-sim", sim + "--wall-error -0.01", 4,
       "diffdrive-sim: --wall-error: must be finite and >= 0 (got -0.01)"},
      {"diffdrive-sim", sim + "--goal-tolerance -1", 4,
       "diffdrive-sim: --goal-tolerance: must be finite and > 0 (got -1)"},
      {"diffdrive-sim", sim + "--icp-max-jump 0", 4, "diffdrive-sim: --icp-max-jump: must be finite and > 0 (got 0)"},
      {"diffdrive-sim", sim + "--scan-log " + d + "/missing/s.h5", 5, "missing"},
      {"icp-localize", "-q -l " + d + "/short.h5", 3, "mismatched lengths: odometry"},
      {"icp-localize", "-q -l " + d + "/ranges.h5", 3, "mismatched lengths: ranges"},
      {"icp-localize", "-q -l " + d + "/robot.h5", 3, "robot 9"},
      {"icp-localize", "-q -l " + d + "/robots-wide.h5", 3, "attribute 'robots' is 4294967300, outside 0..2147483647"},
      {"icp-localize", "-q -l " + d + "/beams-wide.h5", 3, "attribute 'beams' is 4294968016, outside 0..2147483647"},
      {"icp-localize", "-q -l " + d + "/no-arena.h5", 2, "--arena"},
      {"icp-localize", "-q -l " + d + "/no-arena.h5 --arena " + d + "/open.toml", 3, "not a closed polygon"},
      {"icp-localize", "-q -l " + r.field, 3, "schema"},
      {"icp-localize", "-q -l " + d + "/nothing.h5", 3, "nothing.h5"},
      {"icp-localize", "-q -l " + r.log + " --rpe-lag 0", 4, "icp-localize: --rpe-lag: must be >= 1 (got 0)"},
      {"icp-localize", "-q -l " + r.log + " --icp-min-fit-share 2", 4,
       "icp-localize: --icp-min-fit-share: must be in [0, 1] (got 2)"},
      {"icp-localize", "-q -l " + r.log + " --icp-max-iterations 0", 4,
       "icp-localize: --icp-max-iterations: must be >= 1 (got 0)"},
      {"icp-localize", "-q -l " + r.log + " --icp-min-correspondence 1", 4,
       "icp-localize: --icp-min-correspondence: exceeds --icp-max-correspondence (1 > 0.3)"},
  };
  for (const auto& c : cases) check_rejected(c, d + "/out.h5");
}

TEST_CASE("a 1000 km arena runs in the memory of its walls", "[tools]") {
  // Its walls were sampled every centimetre for ICP: 4e8 points, 15.7 GB and 133 s for 20 steps.
  // The wall grid holds its four walls in a few cells.
  const Run& r = hifi_run();
  const std::string d = fresh_dir("hifi_huge");
  std::ofstream(d + "/huge.toml") << "outline = [[-5e5, -5e5], [5e5, -5e5], [5e5, 5e5], [-5e5, 5e5], [-5e5, -5e5]]\n";
  const auto res =
      run_tool("diffdrive-sim", "-q -f " + r.field + " --planner lawnmower --start 30,30 --steps 20 --arena " + d +
                                    "/huge.toml --max-memory-gib 0.5 -o " + d + "/huge.h5");
  CHECK(res.status == 0);
  CHECK(res.stderr_text.empty());
}
