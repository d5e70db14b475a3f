#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "episode/episode_file.hpp"
#include "io/h5.hpp"
#include "run.hpp"

// The reported sd's calibration options: each moves what the episode file reports as the map's
// uncertainty (uncertainty, param_sd) and nothing the planners, the map or the estimates read.
using namespace adfield;

namespace {
const std::string kConfigs = std::string(ADFIELD_SOURCE_DIR) + "/configs/";

bool same(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) return false;
  for (size_t i = 0; i < x.size(); ++i)
    if (!(x[i] == y[i] || (std::isnan(x[i]) && std::isnan(y[i])))) return false;
  return true;
}

// Paths, maps and estimates of two episode files are the same.
void check_same_episode(io::InFile& a, io::InFile& b) {
  std::vector<hsize_t> dims;
  CHECK(same(a.read_doubles("e_map", dims, 1), b.read_doubles("e_map", dims, 1)));
  CHECK(same(a.read_doubles("recon_final", dims, 2), b.read_doubles("recon_final", dims, 2)));
  CHECK(same(a.read_doubles("ident_v", dims, 2), b.read_doubles("ident_v", dims, 2)));
  CHECK(same(a.read_doubles("ident_v_std", dims, 1), b.read_doubles("ident_v_std", dims, 1)));
}

// A 150-step field-1 in d and episode-run's options for a lawnmower episode on it, its sd every
// 50 steps, without the sd added to v's while it is unidentified (no scale or gain scales it).
std::string lawnmower_episode(const std::string& d) {
  const std::string f = d + "/field-1.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-1.toml --steps 150 -o " + f).status == 0);
  return "-q -f " + f + " --planner lawnmower --start 30,30 --uncertainty-every 50 --unidentified-v-sd 0 ";
}
}  // namespace

TEST_CASE("episode-run --parameter-sd-scale widens theta, v's share of the map and nothing else", "[tools]") {
  // The lawnmower's path does not depend on the map's sd: the same episode twice, with the Laplace
  // standard deviations as they are and doubled. param_sd doubles exactly (x4 on the covariance
  // is exact), each uncertainty frame with a parameter part holds more variance (the delta method
  // is not linear: a cell may lose some), the frames before it are equal, the map and the
  // estimates are the same.
  // With the estimator's starts, whose first-acceptance rule reads v's sd at a scale of its own
  // (smoother_map.cpp), so the estimates do not move.
  const std::string d = fresh_dir("episode_sd_scale");
  const std::string common = lawnmower_episode(d);
  REQUIRE(run_tool("episode-run", common + "--parameter-sd-scale 1 -o " + d + "/one.h5").status == 0);
  REQUIRE(run_tool("episode-run", common + "--parameter-sd-scale 2 -o " + d + "/two.h5").status == 0);
  io::InFile a(d + "/one.h5", kEpisodeSchema, kEpisodeSchemaVersion),
      b(d + "/two.h5", kEpisodeSchema, kEpisodeSchemaVersion);
  std::vector<hsize_t> dims;
  const auto sd1 = a.read_doubles("param_sd", dims, 2), sd2 = b.read_doubles("param_sd", dims, 2);
  int finite = 0;
  for (size_t i = 0; i < sd1.size(); ++i) {
    if (std::isnan(sd1[i])) continue;
    ++finite;
    CHECK(sd2[i] == 2.0 * sd1[i]);
  }
  CHECK(finite >= 6);  // k = 100 and 150 at least
  const auto u1 = a.read_doubles("uncertainty", dims, 3), u2 = b.read_doubles("uncertainty", dims, 3);
  const size_t frames = static_cast<size_t>(dims[0]), frame = static_cast<size_t>(dims[1] * dims[2]);
  REQUIRE(sd1.size() == 3 * frames);
  for (size_t f = 0; f < frames; ++f) {
    double v1 = 0, v2 = 0;  // the frame's total variance
    for (size_t i = f * frame; i < (f + 1) * frame; ++i) v1 += u1[i] * u1[i], v2 += u2[i] * u2[i];
    INFO("frame " << f << " variance " << v1 << " -> " << v2);
    if (std::isnan(sd1[3 * f]))
      CHECK(v2 == v1);  // no parameter part yet (fewer than 100 measurements)
    else
      CHECK(v2 > 1.02 * v1);  // measured: +14 % and +3.4 % at k = 50 and 100 on this start
  }
  check_same_episode(a, b);
  const RunResult bad = run_tool("episode-run", common + "--parameter-sd-scale 0 -o " + d + "/bad.h5");
  CHECK(bad.status != 0);
  CHECK(bad.stderr_text.find("parameter-sd-scale") != std::string::npos);
  CHECK_FALSE(file_exists(d + "/bad.h5"));
}

TEST_CASE("episode-run --sd-plume-gain and --parameter-sd-polished calibrate the reported sd and nothing else",
          "[tools]") {
  // The same lawnmower episode three times: with the stationary amplitude's variance, with the
  // plume's amplitude in it (gain 2), and with a polished estimate's covariance its polish
  // subset's. The paths, maps and estimates are the same. The plume's gain leaves theta, v's sd as
  // it was and widens the sd where the map holds the plume; the polished covariance scales the
  // three sd by one factor below 1 wherever a polished estimate is in use.
  const std::string d = fresh_dir("episode_sd_calibration");
  const std::string common = lawnmower_episode(d);
  REQUIRE(run_tool("episode-run", common + "--sd-plume-gain 0 -o " + d + "/base.h5").status == 0);
  REQUIRE(run_tool("episode-run", common + "--sd-plume-gain 2 -o " + d + "/gain.h5").status == 0);
  REQUIRE(run_tool("episode-run", common + "--sd-plume-gain 0 --parameter-sd-polished -o " + d + "/pol.h5").status ==
          0);
  io::InFile base(d + "/base.h5", kEpisodeSchema, kEpisodeSchemaVersion),
      gain(d + "/gain.h5", kEpisodeSchema, kEpisodeSchemaVersion),
      pol(d + "/pol.h5", kEpisodeSchema, kEpisodeSchemaVersion);
  check_same_episode(base, gain);
  check_same_episode(base, pol);
  std::vector<hsize_t> dims;
  const auto sd0 = base.read_doubles("param_sd", dims, 2), sdg = gain.read_doubles("param_sd", dims, 2),
             sdp = pol.read_doubles("param_sd", dims, 2);
  CHECK(same(sd0, sdg));
  int smaller = 0;
  for (size_t fr = 0; fr < sd0.size() / 3; ++fr) {
    if (std::isnan(sd0[3 * fr])) continue;
    const double r = sdp[3 * fr] / sd0[3 * fr];
    INFO("frame " << fr << " polished / fit subset's theta sd " << r);
    CHECK(r <= 1.0);
    CHECK(sdp[3 * fr + 1] / sd0[3 * fr + 1] == Approx(r).epsilon(1e-12));
    CHECK(sdp[3 * fr + 2] / sd0[3 * fr + 2] == Approx(r).epsilon(1e-12));
    if (r < 0.95) ++smaller;
  }
  CHECK(smaller >= 1);
  // The last frame: the plume's cells (the map above half its largest value) are wider with the
  // gain (measured: +17 % of their variance).
  const auto u0 = base.read_doubles("uncertainty", dims, 3), ug = gain.read_doubles("uncertainty", dims, 3);
  const auto map = base.read_doubles("recon_final", dims, 2);
  const size_t frame = map.size(), last = u0.size() / frame - 1;
  const double peak = *std::max_element(map.begin(), map.end());
  double v0 = 0, vg = 0;
  for (size_t i = 0; i < frame; ++i)
    if (map[i] > 0.5 * peak)
      v0 += u0[last * frame + i] * u0[last * frame + i], vg += ug[last * frame + i] * ug[last * frame + i];
  INFO("the plume's variance " << v0 << " -> " << vg);
  CHECK(vg > 1.1 * v0);
}
