#include <catch2/catch.hpp>

#include <H5Cpp.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "episode/episode_file.hpp"
#include "io/h5.hpp"
#include "rejected.hpp"
#include "run.hpp"

using namespace adfield;

namespace {
const std::string kConfigs = std::string(ADFIELD_SOURCE_DIR) + "/configs/";

// A short field-1 and a short field-2 shared by the tests below.
std::string field(const std::string& name) {
  static const std::string d = fresh_dir("episode_fields");
  const std::string path = d + "/" + name + ".h5";
  if (!file_exists(path))
    REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + name + ".toml --steps 60 -o " + path).status == 0);
  return path;
}

// An episode file's ident_accepted reasons attribute: one line per row of the estimates table.
std::string ident_reasons(const std::string& path) {
  H5::H5File h5(path, H5F_ACC_RDONLY);
  const H5::Attribute a = h5.openDataSet("ident_accepted").openAttribute("reasons");
  std::string text;
  a.read(a.getStrType(), text);
  return text;
}

// The marginal estimator's rows of an episode file's estimates table, each with its line of the
// reasons attribute (one line per row).
struct MarginalRow {
  WindowEstimate e;
  std::string reason;
};
std::vector<MarginalRow> marginal_rows(const std::string& path) {
  const EpisodeSummary s = read_episode_summary(path);
  const std::string text = ident_reasons(path);
  std::vector<std::string> lines;
  for (size_t at = 0;;) {
    const size_t nl = text.find('\n', at);
    lines.push_back(text.substr(at, nl == std::string::npos ? std::string::npos : nl - at));
    if (nl == std::string::npos) break;
    at = nl + 1;
  }
  REQUIRE(lines.size() == s.estimates.size());
  std::vector<MarginalRow> out;
  for (size_t i = 0; i < s.estimates.size(); ++i)
    if (s.estimates[i].method == Method::marginal) out.push_back({s.estimates[i], lines[i]});
  return out;
}

// tune-18 of the given length in d, and the options that run its lawnmower from the fifth start
// (seed 1), whose marginal fits the first-acceptance and schedule tests read.
std::string tune18_lawnmower(const std::string& d, int steps) {
  const std::string f = d + "/tune-18.h5";
  REQUIRE(run_tool("adfield-gen",
                   "-q -c " + kConfigs + "suite/tune/tune-18.toml --steps " + std::to_string(steps) + " -o " + f)
              .status == 0);
  // Without the last step's estimate: these episodes are cut short to hold the windows' estimates.
  // The prior refitted on doubling, as when these cases were found (with 1.5-fold refits the fit
  // at k = 75 does not converge instead of falling short of the margin).
  return "-q -f " + f +
         " --planner lawnmower --starts 10 --seed 1 --only 4-4 --marginal-at-end off --prior-refit-data-growth 2 ";
}
}  // namespace

TEST_CASE("episode-run writes one reproducible episode file per start", "[tools]") {
  const std::string d = fresh_dir("episode_ok");
  const std::string f1 = field("field-1");
  for (const char* planner : {"lawnmower", "gradient", "random"}) {
    INFO(planner);
    const RunResult r =
        run_tool("episode-run", std::string("-q -f ") + f1 + " --planner " + planner +
                                    " --starts 3 --seed 7 --save-every 20 -o " + d + "/" + planner + ".h5");
    REQUIRE(r.status == 0);
    const EpisodeSummary s = read_episode_summary(d + "/" + planner + "-002.h5");
    CHECK(s.planner == planner);
    CHECK(s.field_name == "field-1");
    CHECK(s.steps == 61);
    CHECK(s.true_v.y() == -0.8);
    io::InFile in(d + "/" + planner + "-002.h5", kEpisodeSchema, kEpisodeSchemaVersion);
    std::vector<hsize_t> dims;
    in.read_doubles("recon", dims, 3);
    CHECK(dims[0] == 4);  // k = 0, 20, 40, 60
  }
  // Same command and seed, same bytes (the stored options include the output name, so the
  // first run's file is moved aside).
  const std::string cmd = "-q -f " + f1 + " --planner random --starts 2 --seed 3 -o " + d + "/a.h5";
  REQUIRE(run_tool("episode-run", cmd).status == 0);
  REQUIRE(std::rename((d + "/a-001.h5").c_str(), (d + "/first.h5").c_str()) == 0);
  REQUIRE(run_tool("episode-run", cmd).status == 0);
  CHECK(std::system(("cmp -s " + d + "/first.h5 " + d + "/a-001.h5").c_str()) == 0);
}

TEST_CASE("episode-run --only writes the whole run's files for its starts, byte for byte", "[tools]") {
  // What lets the Slurm engine split a cell into array tasks (scripts/run-cell.sh --block).
  const std::string d = fresh_dir("episode_only");
  const std::string whole = "-q -f " + field("field-1") + " --planner random --starts 4 --seed 5 -o " + d + "/ep.h5";
  REQUIRE(run_tool("episode-run", whole).status == 0);
  for (const char* i : {"001", "002", "003"})
    REQUIRE(std::rename((d + "/ep-" + i + ".h5").c_str(), (d + "/whole-" + i + ".h5").c_str()) == 0);
  REQUIRE(run_tool("episode-run", whole + " --only 2-3").status == 0);
  CHECK_FALSE(file_exists(d + "/ep-001.h5"));  // outside the block: not written
  for (const char* i : {"002", "003"}) {
    INFO(i);
    CHECK(std::system(("cmp -s " + d + "/whole-" + i + ".h5 " + d + "/ep-" + i + ".h5").c_str()) == 0);
  }
  REQUIRE(run_tool("episode-run", whole + " --only=1-1").status == 0);
  CHECK(std::system(("cmp -s " + d + "/whole-001.h5 " + d + "/ep-001.h5").c_str()) == 0);
}

TEST_CASE("episode-run --recon smoother writes the uncertainty and recon-eval scores it", "[tools]") {
  const std::string d = fresh_dir("episode_smoother");
  const std::string f1 = field("field-1");
  const std::string common = "-q -f " + f1 + " --planner lawnmower --start 30,30 --seed 4 --save-every 20 ";
  REQUIRE(run_tool("episode-run", common + "--recon smoother --uncertainty-every 30 -o " + d + "/s.h5").status == 0);
  REQUIRE(run_tool("episode-run", common + "--recon insert -o " + d + "/i.h5").status == 0);
  io::InFile in(d + "/s.h5", kEpisodeSchema, kEpisodeSchemaVersion);
  CHECK(in.attr_string("recon") == "smoother");
  std::vector<hsize_t> dims;
  const auto uk = in.read_ints("uncertainty_k", dims, 1);
  CHECK(uk == std::vector<long long>{0, 30, 60});
  const auto sd = in.read_doubles("uncertainty", dims, 3);
  CHECK(dims[0] == 3);
  CHECK(*std::min_element(sd.begin(), sd.end()) >= 0.0);
  const auto cover = in.read_doubles("coverage2", dims, 1);
  for (double c : cover) CHECK((c >= 0.0 && c <= 1.0));
  // The same start with both reconstructions: the smoother's final error is the smaller one.
  const EpisodeSummary s = read_episode_summary(d + "/s.h5"), i = read_episode_summary(d + "/i.h5");
  CHECK(s.recon == "smoother");
  CHECK(i.recon == "insert");
  CHECK(std::isfinite(s.coverage2));
  CHECK(std::isnan(i.coverage2));
  CHECK(s.rmse.back() < i.rmse.back());
  const RunResult r = run_tool("recon-eval", d + "/s.h5 " + d + "/i.h5");
  REQUIRE(r.status == 0);
  // The default reconstruction carries the plain planner name, the source's its own suffix.
  CHECK(r.stdout_text.find("\nlawnmower ") != std::string::npos);
  CHECK(r.stdout_text.find("\nlawnmower/insert ") != std::string::npos);
  CHECK(r.stdout_text.find("lawnmower/smoother") == std::string::npos);
  CHECK(r.stdout_text.find("cov_end") != std::string::npos);
  CHECK(r.stdout_text.find("nlpd_trim") != std::string::npos);
  CHECK(r.stdout_text.find("above_empty") != std::string::npos);
}

TEST_CASE("episode-run --prior-anisotropic fits the columns' length apart and records it", "[tools]") {
  // field-1's blobs are 10 cells in the rows and 14 in the columns: fitted apart, every fit's
  // columns' length is the longer one; fitted isotropic (the default), the two are the same.
  const std::string d = fresh_dir("episode_anisotropic");
  const std::string f = d + "/field-1.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-1.toml --steps 150 -o " + f).status == 0);
  const std::string common = "-q -f " + f + " --planner lawnmower --start 30,30 ";
  REQUIRE(run_tool("episode-run", common + "-o " + d + "/iso.h5").status == 0);
  REQUIRE(run_tool("episode-run", common + "--prior-anisotropic -o " + d + "/an.h5").status == 0);
  for (const char* name : {"iso", "an"}) {
    INFO(name);
    io::InFile in(d + "/" + name + ".h5", kEpisodeSchema, kEpisodeSchemaVersion);
    std::vector<hsize_t> dims;
    const auto prior = in.read_doubles("prior_fit", dims, 2);
    const auto length_col = in.read_doubles("prior_fit_length_col", dims, 1);
    REQUIRE(length_col.size() >= 4);  // k = 24, 37, 56, 85, ... and the last step
    REQUIRE(prior.size() == 3 * length_col.size());
    for (size_t i = 0; i < length_col.size(); ++i) {
      INFO("fit " << i << ": rows " << prior[3 * i] << ", columns " << length_col[i]);
      if (std::string(name) == "iso")
        CHECK(length_col[i] == prior[3 * i]);
      else
        CHECK(length_col[i] > 1.3 * prior[3 * i]);  // measured: 1.5-2.3
    }
  }
}

TEST_CASE("the first marginal estimate must gain 2 nats on the parameters in use and be precise", "[tools]") {
  // tune-18's lawnmower from its fifth start (seed 1): at k = 75 the best start's fit gains only
  // 1.79 nats on theta = 0, v = 0 (the plume is barely seen) and is refused for it; at k = 125 the
  // next one is accepted. Without the starts and the margin (--no-marginal-starts) no such reason.
  // The search before (--no-newton-saddle-free): the saddle-free steps take that fit to theta = 0,
  // where it does not converge (refused for that instead), and accept the same estimate at k = 125.
  const std::string d = fresh_dir("episode_first_margin");
  const std::string common = tune18_lawnmower(d, 130) + "--no-newton-saddle-free ";
  REQUIRE(run_tool("episode-run", common + "-o " + d + "/on.h5").status == 0);
  REQUIRE(run_tool("episode-run", common + "--no-marginal-starts -o " + d + "/off.h5").status == 0);
  const auto on = marginal_rows(d + "/on-004.h5"), off = marginal_rows(d + "/off-004.h5");
  REQUIRE(on.size() == 2);
  CHECK(on[0].e.made_at == 75);
  CHECK_FALSE(on[0].e.accepted);
  CHECK(on[0].reason.find("the first estimate gains 1.79") != std::string::npos);
  CHECK(on[1].e.made_at == 125);
  CHECK(on[1].e.accepted);
  REQUIRE_FALSE(off.empty());
  for (const auto& row : off) CHECK(row.reason.find("first estimate") == std::string::npos);
  // ... and be precise: field-2's lawnmower from its twelfth start (seed 1) finds at k = 75 an
  // estimate whose standard error of v (the map's: Laplace times 2) is 0.21, refused; at k = 125
  // one is accepted.
  const std::string f2 = d + "/field-2.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-2.toml --steps 130 -o " + f2).status == 0);
  REQUIRE(run_tool("episode-run",
                   "-q -f " + f2 + " --planner lawnmower --starts 30 --seed 1 --only 11-11 --marginal-at-end off -o " +
                       d + "/f2.h5")
              .status == 0);
  const auto f2rows = marginal_rows(d + "/f2-011.h5");
  REQUIRE(f2rows.size() == 2);
  CHECK(f2rows[0].e.made_at == 75);
  CHECK_FALSE(f2rows[0].e.accepted);
  CHECK(f2rows[0].reason.find("the first estimate's standard error of v 0.21") != std::string::npos);
  CHECK(f2rows[1].e.accepted);
}

TEST_CASE("episode-run --marginal-every-first spaces the marginal fits until one is accepted", "[tools]") {
  // tune-18's lawnmower from its fifth start (seed 1), the windows every 25 steps: with
  // --marginal-confirm-after 0 a marginal fit at most every 50 (75 refused, 125 accepted, 175);
  // with 25 until one is accepted, 75 (refused) and 100 (accepted), then 50 apart again (150,
  // 200). By default the one after the first accepted comes 25 steps after it (125, then 150).
  const std::string d = fresh_dir("episode_marginal_first");
  const std::string common = tune18_lawnmower(d, 210);
  const std::string before = common + "--marginal-confirm-after 0 ";
  REQUIRE(run_tool("episode-run", before + "-o " + d + "/every.h5").status == 0);
  REQUIRE(run_tool("episode-run", before + "--marginal-every-first 25 -o " + d + "/first.h5").status == 0);
  REQUIRE(run_tool("episode-run", common + "-o " + d + "/confirm.h5").status == 0);
  auto marginal = [](const std::string& path) {
    std::vector<std::pair<int, bool>> out;
    for (const MarginalRow& r : marginal_rows(path)) out.emplace_back(r.e.made_at, r.e.accepted);
    return out;
  };
  using Rows = std::vector<std::pair<int, bool>>;
  CHECK(marginal(d + "/every-004.h5") == Rows{{75, false}, {125, true}, {175, true}});
  // The first two rows in full (refused, then accepted), the later ones' steps.
  auto check_rows = [](const Rows& rows, int refused_at, int accepted_at, const std::vector<int>& later) {
    REQUIRE(rows.size() == 2 + later.size());
    CHECK(rows[0] == std::make_pair(refused_at, false));
    CHECK(rows[1] == std::make_pair(accepted_at, true));
    for (size_t i = 0; i < later.size(); ++i) CHECK(rows[2 + i].first == later[i]);
  };
  check_rows(marginal(d + "/first-004.h5"), 75, 100, {150, 200});
  check_rows(marginal(d + "/confirm-004.h5"), 75, 125, {150, 200});
  for (const std::string opt : {"--marginal-every-first -1", "--marginal-confirm-after -1"}) {
    const RunResult bad = run_tool("episode-run", common + opt + " -o " + d + "/bad.h5");
    CHECK(bad.status != 0);
    CHECK(bad.stderr_text.find(opt.substr(0, opt.find(' '))) != std::string::npos);
    CHECK_FALSE(file_exists(d + "/bad-004.h5"));
  }
}

TEST_CASE("the marginal estimator refuses an optimum on its search bound", "[tools]") {
  // field-1's theta is 1: with the search box cut to theta <= 0.7 the likelihood climbs to the box's
  // wall (theta-hat 0.696-0.70 at k = 75, 125 and 225 from this start), which is no estimate and
  // must not pass the gate.
  const std::string d = fresh_dir("episode_bound");
  const std::string f = d + "/field-1.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-1.toml --steps 250 -o " + f).status == 0);
  REQUIRE(run_tool("episode-run",
                   "-q -f " + f + " --planner lawnmower --start 60,25 --gate-theta-max 0.7 -o " + d + "/ep.h5")
              .status == 0);
  const EpisodeSummary s = read_episode_summary(d + "/ep.h5");
  int near_bound = 0;
  for (const WindowEstimate& e : s.estimates)
    if (e.method == Method::marginal && e.theta >= 0.98 * 0.7) {
      ++near_bound;
      CHECK_FALSE(e.accepted);
    }
  CHECK(near_bound >= 1);
  // The reason is on record: the file's reasons attribute says which bound.
  CHECK(ident_reasons(d + "/ep.h5").find("on the search bound 0.7") != std::string::npos);
}

TEST_CASE("the marginal estimator refuses an estimate no better than in use and holds a contradiction", "[tools]") {
  // field-2 (theta 1, v = [0.7, 0.3]), the lawnmower with --marginal-gate, from two starts that drive
  // the gate (marginal_gate.hpp): from 17,17 the estimate at k = 275 gains less than 2 nats on the
  // parameters in use; from 8,30 the estimate at k = 175 contradicts the (wrong) one accepted at
  // k = 125 by 5 standard errors and is held. Neither may change the parameters the map uses. The
  // estimator without its starts (--no-marginal-starts): with them the wrong estimate at k = 125
  // is not found, so nothing contradicts.
  const std::string d = fresh_dir("episode_gate");
  const std::string f = d + "/field-2.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-2.toml -o " + f).status == 0);
  auto v_used = [](const std::string& path) {
    H5::H5File h5(path, H5F_ACC_RDONLY);
    const H5::DataSet ds = h5.openDataSet("v_used");
    hsize_t dims[2];
    ds.getSpace().getSimpleExtentDims(dims);
    std::vector<double> v(dims[0] * dims[1]);
    ds.read(v.data(), H5::PredType::NATIVE_DOUBLE);
    return v;
  };
  for (const std::string start : {"17,17", "8,30"}) {
    INFO("start " << start);
    const std::string ep = d + "/ep-" + start + ".h5";
    // (--marginal-confirm-after 0: the estimates every 50 steps from the first accepted, on which
    // these cases were found. From 8,30 the search before, --no-newton-saddle-free: the
    // saddle-free search finds theta 1.14, v [0.77, 0.30] at k = 75 instead, and nothing is wrong to
    // contradict.)
    const std::string search = start == "8,30" ? "--no-newton-saddle-free " : "";
    REQUIRE(run_tool("episode-run", "-q -f " + f +
                                        " --planner lawnmower --marginal-gate --no-marginal-starts "
                                        "--marginal-confirm-after 0 " +
                                        search + "--start " + start + " -o " + ep)
                .status == 0);
    const std::string text = ident_reasons(ep);
    const std::vector<double> v = v_used(ep);
    int gated = 0;
    for (const MarginalRow& r : marginal_rows(ep)) {
      const WindowEstimate& e = r.e;
      if (e.accepted) continue;
      const bool margin = start == "17,17" && e.made_at == 275;
      const bool held = start == "8,30" && e.made_at == 175;
      if (!margin && !held) continue;
      ++gated;
      // The map's v after the step is what it was before it.
      const size_t k = static_cast<size_t>(e.made_at);
      CHECK(v[2 * k] == v[2 * (k - 1)]);
      CHECK(v[2 * k + 1] == v[2 * (k - 1) + 1]);
    }
    CHECK(gated == 1);
    if (start == "17,17")
      CHECK(text.find("nats above the parameters in use, need 2") != std::string::npos);
    else
      CHECK(text.find("held until the next estimate confirms it") != std::string::npos);
  }
}

TEST_CASE("recon-eval prints a table, writes aggregates and checks thresholds", "[tools]") {
  const std::string d = fresh_dir("eval_ok");
  const std::string f1 = field("field-1");
  REQUIRE(
      run_tool("episode-run", "-q -f " + f1 + " --planner lawnmower --starts 4 --seed 2 -o " + d + "/lm.h5").status ==
      0);
  const RunResult r = run_tool("recon-eval", d + "/lm-*.h5 --out-h5 " + d + "/m.h5 --out-csv " + d + "/m.csv");
  REQUIRE(r.status == 0);
  CHECK(r.stdout_text.find("lawnmower") != std::string::npos);
  CHECK(r.stdout_text.find("mean_final_e_M") != std::string::npos);
  io::InFile m(d + "/m.h5", "adfield.metrics");
  std::vector<hsize_t> dims;
  const auto mean = m.read_doubles("e_map_mean", dims, 1);
  const auto lo = m.read_doubles("e_map_min", dims, 1), hi = m.read_doubles("e_map_max", dims, 1);
  REQUIRE(mean.size() == 61);
  for (size_t k = 0; k < mean.size(); ++k) {
    REQUIRE(lo[k] <= mean[k]);
    REQUIRE(mean[k] <= hi[k]);
  }
  std::ifstream csv(d + "/m.csv");
  std::string header;
  std::getline(csv, header);
  CHECK(header.rfind("k,count,e_map_mean", 0) == 0);
  CHECK(run_tool("recon-eval", "-q " + d + "/lm-*.h5 --max-final-error 1").status == 6);
  CHECK(run_tool("recon-eval", "-q " + d + "/lm-*.h5 --max-final-error 1e9").status == 0);
}

TEST_CASE("episode-run and recon-eval reject bad input with one line and no output", "[tools]") {
  const std::string d = fresh_dir("episode_bad");
  const std::string f1 = field("field-1"), f2 = field("field-2");
  std::ofstream(d + "/junk.h5") << "junk";
  const BadInput cases[] = {
      {"episode-run", "-f " + d + "/junk.h5 --start 50,50", 3, "not an HDF5 file"},
      {"episode-run", "-f " + d + "/none.h5 --start 50,50", 3, "none.h5"},
      {"episode-run", "-f " + f1 + " --start 3,50", 4, "closer than h = 5"},
      {"episode-run", "-f " + f1 + " --start 500,50", 4, "outside the domain"},
      {"episode-run", "-f " + f1 + " --start 50,50 --planner astar", 2, "unknown planner 'astar'"},
      {"episode-run", "-f " + f1 + " --start 50,50 --sigma nan", 4, "sigma"},
      {"episode-run", "-f " + f1 + " --start 50,50 --steps 100", 4, "exceeds the field file's 60"},
      {"episode-run", "-f " + f1, 2, "--start ROW,COL or --starts N"},
      {"episode-run", "-f " + f1 + " --start 50", 2, "--start"},
  };
  for (const BadInput& c : cases) check_rejected(c, d + "/out.h5");
  // A field file given where an episode is expected, and mixed fields.
  REQUIRE(run_tool("episode-run", "-q -f " + f1 + " --start 50,50 -o " + d + "/e1.h5").status == 0);
  REQUIRE(run_tool("episode-run", "-q -f " + f2 + " --start 50,50 -o " + d + "/e2.h5").status == 0);
  const RunResult wrong = run_tool("recon-eval", f1 + " --out-csv " + d + "/m.csv");
  CHECK(wrong.status == 3);
  CHECK(wrong.stderr_text.find("schema is 'adfield.field', expected 'adfield.episode'") != std::string::npos);
  const RunResult mixed = run_tool("recon-eval", d + "/e1.h5 " + d + "/e2.h5 --out-csv " + d + "/m.csv");
  CHECK(mixed.status == 3);
  CHECK(mixed.stderr_text.find("--allow-mixed") != std::string::npos);
  CHECK_FALSE(file_exists(d + "/m.csv"));
  CHECK(run_tool("recon-eval", "-q " + d + "/e1.h5 " + d + "/e2.h5 --allow-mixed").status == 0);
  // One unwritable output means none is written.
  const RunResult nodir =
      run_tool("recon-eval", "-q " + d + "/e1.h5 --out-h5 " + d + "/m.h5 --out-csv " + d + "/no/m.csv");
  CHECK(nodir.status == 5);
  CHECK_FALSE(file_exists(d + "/m.h5"));
}
