#include "episode/episode_file.hpp"

#include <cmath>
#include <limits>

#include "common/errors.hpp"
#include "io/h5.hpp"

namespace adfield {

namespace {
const char* view_scope_name(ViewScopeMode m) { return m == ViewScopeMode::oracle ? "oracle" : "estimate"; }

/// The window estimates as a table of datasets ident_*, one row per estimate (docs/hdf5.md).
void write_estimates(H5::Group& root, const std::vector<WindowEstimate>& es) {
  const hsize_t n = es.size();
  std::vector<long long> made(n), method(n), window(2 * n), samples(n), accepted(n);
  std::vector<double> theta(n), v(2 * n), residual(n), v_std(n);
  std::string reasons;
  for (hsize_t i = 0; i < n; ++i) {
    const WindowEstimate& e = es[i];
    made[i] = e.made_at;
    method[i] = static_cast<int>(e.method);
    window[2 * i] = e.k0;
    window[2 * i + 1] = e.k1;
    samples[i] = e.samples;
    accepted[i] = e.accepted ? 1 : 0;
    theta[i] = e.theta;
    v[2 * i] = e.v.x();
    v[2 * i + 1] = e.v.y();
    residual[i] = e.residual;
    v_std[i] = e.v_std;
    reasons += (i ? "\n" : "") + (e.accepted ? std::string("accepted") : e.reason);
  }
  io::write_ints(root, "ident_k", made.data(), {n}, "step");
  H5::DataSet m = io::write_ints(root, "ident_method", method.data(), {n}, "estimator index");
  io::set_attr(m, "names", method_names_attr());
  io::write_ints(root, "ident_window", window.data(), {n, 2}, "step (first, last)");
  io::write_doubles(root, "ident_theta", theta.data(), {n}, "length^2/time (NaN: not estimated)");
  io::write_doubles(root, "ident_v", v.data(), {n, 2}, "length/time (NaN: not estimated)");
  io::write_doubles(root, "ident_residual", residual.data(), {n}, "method's own (spacetime: concentration rms)");
  io::write_doubles(root, "ident_v_std", v_std.data(), {n}, "length/time");
  io::write_ints(root, "ident_samples", samples.data(), {n}, "steps");
  H5::DataSet a = io::write_ints(root, "ident_accepted", accepted.data(), {n}, "1 passed the gate, 0 not");
  io::set_attr(a, "reasons", reasons);
}

void write_planner_log(H5::Group& root, const PlannerLog& log) {
  std::vector<long long> det(log.detections.begin(), log.detections.end());
  io::write_ints(root, "detections", det.data(), {det.size()}, "step");
  const hsize_t n = log.destinations.size();
  std::vector<long long> k(n), chosen(2 * n), offsets(n + 1, 0), cand;
  std::vector<double> weights;
  for (hsize_t i = 0; i < n; ++i) {
    const DestinationChoice& d = log.destinations[i];
    k[i] = d.k;
    chosen[2 * i] = d.chosen.row;
    chosen[2 * i + 1] = d.chosen.col;
    for (size_t j = 0; j < d.candidates.size(); ++j) {
      cand.push_back(d.candidates[j].row);
      cand.push_back(d.candidates[j].col);
      weights.push_back(d.weights[j]);
    }
    offsets[i + 1] = static_cast<long long>(weights.size());
  }
  io::write_ints(root, "destination_k", k.data(), {n}, "step");
  io::write_ints(root, "destination_cells", chosen.data(), {n, 2}, "cells (row, col)");
  io::write_ints(root, "destination_offsets", offsets.data(), {n + 1}, "index into destination_candidates");
  io::write_ints(root, "destination_candidates", cand.data(), {weights.size(), 2}, "cells (row, col)");
  io::write_doubles(root, "destination_weights", weights.data(), {weights.size()}, "cells (eq. 22)");
}
/// The smoother's uncertainty maps, their calibration, and its prior fits (empty for insert).
void write_uncertainty(H5::Group& root, const EpisodeRecord& rec, const Grid& g) {
  const hsize_t n = rec.uncertainty_k.size();
  std::vector<long long> uk(rec.uncertainty_k.begin(), rec.uncertainty_k.end());
  io::write_ints(root, "uncertainty_k", uk.data(), {n}, "step");
  H5::DataSet uf = io::create_frames(root, "uncertainty", n, static_cast<hsize_t>(g.rows), static_cast<hsize_t>(g.cols),
                                     "concentration (posterior standard deviation)", io::FrameStorage::f32_plain);
  for (hsize_t i = 0; i < n; ++i)
    io::write_frame(uf, i, rec.uncertainty[i].data(), static_cast<hsize_t>(g.rows), static_cast<hsize_t>(g.cols));
  io::write_doubles(root, "coverage2", rec.coverage2.data(), {n}, "share of interior cells with |z - z_hat| <= 2 sd");
  io::write_doubles(root, "coverage1", rec.coverage1.data(), {n}, "share of interior cells with |z - z_hat| <= 1 sd");
  io::write_doubles(root, "coverage3", rec.coverage3.data(), {n}, "share of interior cells with |z - z_hat| <= 3 sd");
  io::write_doubles(root, "nlpd", rec.nlpd.data(), {n}, "nats per cell (mean negative log predictive density)");
  std::vector<double> psd(3 * n);
  for (hsize_t i = 0; i < n; ++i)
    for (int j = 0; j < 3; ++j) psd[3 * i + static_cast<hsize_t>(j)] = rec.param_sd[i](j);
  H5::DataSet ps = io::write_doubles(root, "param_sd", psd.data(), {n, 3},
                                     "length^2/time, length/time (x2); NaN: not included in the map's uncertainty");
  io::set_attr(ps, "columns", "theta,vx,vy");
  const hsize_t f = rec.prior_fits.size();
  std::vector<long long> fk(f), fm(f);
  std::vector<double> prior(3 * f), lml(f), memory(f), length_col(f);
  for (hsize_t i = 0; i < f; ++i) {
    fk[i] = rec.prior_fits[i].k;
    fm[i] = rec.prior_fits[i].measurements;
    prior[3 * i] = rec.prior_fits[i].length;
    prior[3 * i + 1] = rec.prior_fits[i].amplitude;
    prior[3 * i + 2] = rec.prior_fits[i].model_sd;
    lml[i] = rec.prior_fits[i].lml_per_measurement;
    memory[i] = rec.prior_fits[i].memory;
    length_col[i] = rec.prior_fits[i].length_col;
  }
  io::write_ints(root, "prior_fit_k", fk.data(), {f}, "step");
  H5::DataSet pd = io::write_doubles(root, "prior_fit", prior.data(), {f, 3}, "cells, concentration, concentration");
  io::set_attr(pd, "columns", "length,amplitude,model_sd");
  io::write_doubles(root, "prior_fit_lml", lml.data(), {f}, "nats per measurement (of the fitted subset)");
  io::write_ints(root, "prior_fit_measurements", fm.data(), {f}, "measurements so far");
  io::write_doubles(root, "prior_fit_memory", memory.data(), {f}, "steps (lambda; 0: never forgets)");
  io::write_doubles(root, "prior_fit_length_col", length_col.data(), {f},
                    "cells (the columns' length; the rows' is prior_fit's first column)");
  std::vector<long long> ek(rec.empty_map_k.begin(), rec.empty_map_k.end());
  io::write_ints(root, "empty_map_k", ek.data(), {ek.size()}, "step");
}
/// High fidelity: the robots' true, odometry and localised poses per step (group robots).
void write_robot_poses(H5::Group& root, const std::vector<RobotPoses>& poses, const EpisodeMeta& meta) {
  H5::Group g = root.createGroup("robots");
  io::set_attr(g, "arena", meta.arena);
  io::set_attr(g, "cell_m", meta.cell_m);
  io::set_attr(g, "ticks_per_step", meta.ticks_per_step);
  io::set_attr(g, "tick_s", meta.tick_s);
  const hsize_t K = poses.size();
  std::vector<double> t(12 * K), o(12 * K), l(12 * K);
  std::vector<long long> st(4 * K);
  for (hsize_t i = 0; i < K; ++i)
    for (size_t r = 0; r < 4; ++r) {
      for (size_t j = 0; j < 3; ++j) {
        t[12 * i + 3 * r + j] = poses[i].truth[r][j];
        o[12 * i + 3 * r + j] = poses[i].odometry[r][j];
        l[12 * i + 3 * r + j] = poses[i].localized[r][j];
      }
      st[4 * i + r] = poses[i].status[r];
    }
  const char* units = "m, m, rad (x along rows, y along columns; map frame)";
  io::write_doubles(g, "true_pose", t.data(), {K, 4, 3}, units);
  io::write_doubles(g, "odometry_pose", o.data(), {K, 4, 3}, units);
  io::write_doubles(g, "localized_pose", l.data(), {K, 4, 3}, units);
  H5::DataSet s = io::write_ints(g, "icp_status", st.data(), {K, 4}, "status of the step's last scan");
  io::set_attr(s, "names", meta.status_names);
}
}  // namespace

EpisodeMeta episode_meta(const FieldSeries& field) {
  EpisodeMeta meta;
  meta.field_name = field.name;
  meta.field_params = field.params;
  meta.grid = field.grid;
  meta.ts = field.ts;
  return meta;
}

namespace {
// The root's attributes: the field, the start, the options that shape the episode, how it ended.
void write_episode_attributes(H5::Group& root, const EpisodeRecord& rec, const EpisodeParams& params,
                              const EpisodeMeta& meta) {
  const hsize_t K = static_cast<hsize_t>(rec.steps());
  io::set_attr(root, "planner", rec.planner);
  io::set_attr(root, "field_path", meta.field_path);
  io::set_attr(root, "field_name", meta.field_name);
  io::set_attr(root, "field_id", meta.field_id);
  io::set_attr(root, "field_theta", meta.field_params.theta);
  io::set_attr(root, "field_v", std::vector<double>{meta.field_params.v.x(), meta.field_params.v.y()});
  io::set_attr(root, "rows", meta.grid.rows);
  io::set_attr(root, "cols", meta.grid.cols);
  io::set_attr(root, "dx", meta.grid.dx);
  io::set_attr(root, "ts", meta.ts);
  io::set_attr(root, "start", std::vector<double>{double(rec.start.row), double(rec.start.col)});
  io::set_attr(root, "seed", static_cast<long long>(rec.seed));
  io::set_attr(root, "sigma", params.sigma);
  io::set_attr(root, "h_cells", params.formation.h_cells);
  io::set_attr(root, "view_scope", view_scope_name(params.view_scope));
  io::set_attr(root, "v_estimator", method_name(params.v_estimator));
  io::set_attr(root, "theta_estimator", method_name(params.theta_estimator));
  io::set_attr(root, "identify_after", params.identify_after);
  io::set_attr(root, "known_params", params.known_params ? 1 : 0);
  io::set_attr(root, "identified_at", rec.identified_at);
  io::set_attr(root, "steps", static_cast<long long>(K));
  io::set_attr(root, "end_reason", rec.end_reason);
  io::set_attr(root, "return", rec.episode_return);
  io::set_attr(root, "options", meta.options);
  io::set_attr(root, "recon", rec.recon);
}

// One row a step: where the formation was, what it measured and did, the filter, the parameters
// in use and the map's errors.
void write_episode_steps(H5::Group& root, const EpisodeRecord& rec, const EpisodeParams& params) {
  const hsize_t K = static_cast<hsize_t>(rec.steps());
  std::vector<long long> k(K), centre(2 * K), robots(8 * K), action(K), mode(K);
  std::vector<double> meas(4 * K), state(6 * K), var(6 * K), v_joint(2 * K), v_used(2 * K), e_norm(K);
  for (hsize_t i = 0; i < K; ++i) {
    k[i] = static_cast<long long>(i);
    centre[2 * i] = rec.centre[i].row;
    centre[2 * i + 1] = rec.centre[i].col;
    const auto cells = robot_cells(params.formation, rec.centre[i]);
    for (int r = 0; r < 4; ++r) {
      robots[8 * i + 2 * r] = cells[static_cast<size_t>(r)].row;
      robots[8 * i + 2 * r + 1] = cells[static_cast<size_t>(r)].col;
      meas[4 * i + r] = rec.measurements[i][static_cast<size_t>(r)];
    }
    for (int j = 0; j < 6; ++j) {
      state[6 * i + j] = rec.filter_state[i](j);
      var[6 * i + j] = rec.filter_var[i](j);
    }
    action[i] = rec.action[i];
    mode[i] = rec.mode[i];
    v_joint[2 * i] = rec.v_joint[i].x();
    v_joint[2 * i + 1] = rec.v_joint[i].y();
    v_used[2 * i] = rec.v_used[i].x();
    v_used[2 * i + 1] = rec.v_used[i].y();
    e_norm[i] = rec.field_mass[i] > 0 ? rec.e_map[i] / rec.field_mass[i] : 0.0;
  }
  io::write_ints(root, "k", k.data(), {K}, "step");
  io::write_ints(root, "centre_cells", centre.data(), {K, 2}, "cells (row, col)");
  io::write_ints(root, "robot_cells", robots.data(), {K, 4, 2}, "cells (row, col)");
  H5::DataSet a = io::write_ints(root, "action", action.data(), {K}, "action index");
  io::set_attr(a, "names",
               "0 stay, 1 up, 2 down, 3 left, 4 right, 5 up_left, 6 up_right, 7 down_left, 8 down_right; -1 none");
  H5::DataSet md = io::write_ints(root, "mode", mode.data(), {K}, "planner mode of the action at k");
  io::set_attr(md, "names", std::string(kModeNames) + "; -1 none");
  io::write_doubles(root, "measurements", meas.data(), {K, 4}, "concentration");
  H5::DataSet s = io::write_doubles(root, "filter_state", state.data(), {K, 6},
                                    "concentration, concentration/length (x2), concentration/length^2 (x3)");
  io::set_attr(s, "columns", "z_c,dz_dx,dz_dy,d2z_dx2,d2z_dxdy,d2z_dy2");
  io::write_doubles(root, "filter_var", var.data(), {K, 6}, "square of filter_state units");
  io::write_doubles(root, "theta_source", rec.theta_source.data(), {K}, "length^2/time");
  io::write_doubles(root, "theta_joint", rec.theta_joint.data(), {K}, "length^2/time");
  io::write_doubles(root, "theta_used", rec.theta_used.data(), {K}, "length^2/time");
  io::write_doubles(root, "v_joint", v_joint.data(), {K, 2}, "length/time");
  io::write_doubles(root, "v_used", v_used.data(), {K, 2}, "length/time");
  io::write_doubles(root, "e_map", rec.e_map.data(), {K}, "concentration (sum over cells)");
  io::write_doubles(root, "e_map_norm", e_norm.data(), {K}, "1");
  io::write_doubles(root, "rmse", rec.rmse.data(), {K}, "concentration (root mean square over cells)");
  io::write_doubles(root, "reward", rec.reward.data(), {K}, "reward (a * sum_Gamma z; +-R_max at the end)");
  io::write_doubles(root, "field_mass", rec.field_mass.data(), {K}, "concentration (sum over cells)");
}

// The saved reconstructions (frames every --save-every steps and the last).
void write_saved_frames(H5::Group& root, const EpisodeRecord& rec, const Grid& grid) {
  const hsize_t n = rec.saved_k.size();
  std::vector<long long> rk(rec.saved_k.begin(), rec.saved_k.end());
  io::write_ints(root, "recon_k", rk.data(), {n}, "step");
  H5::DataSet rf = io::create_frames(root, "recon", n, static_cast<hsize_t>(grid.rows), static_cast<hsize_t>(grid.cols),
                                     "concentration", io::FrameStorage::f32_plain);
  for (hsize_t i = 0; i < n; ++i)
    io::write_frame(rf, i, rec.saved_frames[i].data(), static_cast<hsize_t>(grid.rows),
                    static_cast<hsize_t>(grid.cols));
}
}  // namespace

void write_episode_file(const std::string& path, const EpisodeRecord& rec, const EpisodeParams& params,
                        const EpisodeMeta& meta) {
  io::OutFile out(path, kEpisodeSchema, kEpisodeSchemaVersion, meta.tool);
  H5::Group& root = out.root();
  const hsize_t K = static_cast<hsize_t>(rec.steps());
  write_episode_attributes(root, rec, params, meta);
  write_episode_steps(root, rec, params);
  write_estimates(root, rec.estimates);
  // The reconstruction at the last step, always (recon-eval's forecast starts from it).
  H5::DataSet fin =
      io::write_doubles(root, "recon_final", rec.final_frame.data(),
                        {static_cast<hsize_t>(meta.grid.rows), static_cast<hsize_t>(meta.grid.cols)}, "concentration");
  io::set_attr(fin, "k", static_cast<long long>(K) - 1);
  write_planner_log(root, rec.planner_log);
  if (!rec.robot_poses.empty()) write_robot_poses(root, rec.robot_poses, meta);
  std::vector<long long> reruns(rec.reruns.begin(), rec.reruns.end());
  io::write_ints(root, "reruns", reruns.data(), {reruns.size()}, "step");
  write_saved_frames(root, rec, meta.grid);
  write_uncertainty(root, rec, meta.grid);
  out.commit();
}

namespace {
// The episode's attributes: who ran it, on which field, from where, with what outcome.
void read_identity(io::InFile& in, const std::string& path, EpisodeSummary& s) {
  s.planner = in.attr_string("planner");
  s.field_name = in.attr_string("field_name");
  s.field_id = in.attr_string("field_id");
  s.end_reason = in.attr_string("end_reason");
  if (in.has_attr("tool")) s.tool = in.attr_string("tool");
  s.true_theta = in.attr_double("field_theta");
  const auto v = in.attr_doubles("field_v");
  const auto st = in.attr_doubles("start");
  if (v.size() != 2 || st.size() != 2) throw InputError(path + ": attributes 'field_v' and 'start' must hold 2 values");
  s.true_v = Vec2(v[0], v[1]);
  s.start = Cell{io::whole_number(st[0], path + ": attribute 'start'"),
                 io::whole_number(st[1], path + ": attribute 'start'")};
  s.identified_at = in.attr_int("identified_at", -1, std::numeric_limits<int>::max());
  s.episode_return = in.attr_double("return");
}

// The per-step series (e_map, its normalised form, the field's mass), the last parameters of each
// kind, and the grid and time step.
void read_series(io::InFile& in, const std::string& path, EpisodeSummary& s) {
  std::vector<hsize_t> dims;
  s.e_map = in.read_doubles("e_map", dims, 1);
  s.e_map_norm = in.read_doubles("e_map_norm", dims, 1);
  s.steps = static_cast<int>(s.e_map.size());
  if (s.steps == 0) throw InputError(path + ": episode has no steps");
  if (s.e_map_norm.size() != s.e_map.size()) throw InputError(path + ": 'e_map' and 'e_map_norm' differ in length");
  const auto last = [&](const char* name) {
    const std::vector<double> x = in.read_doubles(name, dims);
    if (x.empty()) throw InputError(path + ": dataset '" + std::string(name) + "' is empty");
    return x;
  };
  s.theta_source = last("theta_source").back();
  s.theta_joint = last("theta_joint").back();
  s.theta_used = last("theta_used").back();
  const auto vj = last("v_joint"), vu = last("v_used");
  s.v_joint = Vec2(vj[vj.size() - 2], vj.back());
  s.v_used = Vec2(vu[vu.size() - 2], vu.back());
  for (double e : s.e_map)
    if (!std::isfinite(e)) throw InputError(path + ": 'e_map' holds NaN or Inf");
  s.field_mass = in.read_doubles("field_mass", dims, 1);
  if (s.field_mass.size() != s.e_map.size()) throw InputError(path + ": 'field_mass' and 'e_map' differ in length");
  s.rows = in.attr_int("rows", 0, std::numeric_limits<int>::max());
  s.cols = in.attr_int("cols", 0, std::numeric_limits<int>::max());
  s.dx = in.attr_double("dx");
  s.ts = in.attr_double("ts");
  if (in.has_attr("known_params")) s.known_params = in.attr_int("known_params") != 0;
}

// Schema version 2: the estimators in use and every window's estimate (ident_*).
void read_estimates(io::InFile& in, const std::string& path, EpisodeSummary& s) {
  s.v_estimator = parse_method(path + ": attribute 'v_estimator'", in.attr_string("v_estimator"));
  s.theta_estimator = parse_method(path + ": attribute 'theta_estimator'", in.attr_string("theta_estimator"));
  constexpr int kMaxInt = std::numeric_limits<int>::max();
  std::vector<hsize_t> dims;
  const auto made = in.read_ints("ident_k", dims, 1, -1, kMaxInt);
  const auto method = in.read_ints("ident_method", dims, 1, 0, kNumMethods - 1);
  const auto window = in.read_ints("ident_window", dims, 0, -kMaxInt, kMaxInt);
  const auto theta = in.read_doubles("ident_theta", dims, 1);
  const auto v = in.read_doubles("ident_v", dims);
  const auto accepted = in.read_ints("ident_accepted", dims, 1);
  const size_t n = made.size();
  if (method.size() != n || theta.size() != n || accepted.size() != n || v.size() != 2 * n || window.size() != 2 * n)
    throw InputError(path + ": the ident_* datasets differ in length");
  for (size_t i = 0; i < n; ++i) {
    WindowEstimate e;
    e.method = static_cast<Method>(method[i]);
    e.made_at = made[i];
    e.k0 = window[2 * i];
    e.k1 = window[2 * i + 1];
    e.theta = theta[i];
    e.v = Vec2(v[2 * i], v[2 * i + 1]);
    e.accepted = accepted[i] != 0;
    s.estimates.push_back(e);
  }
  s.has_recon_final = in.has_dataset("recon_final");
}

// Written since the smoother: the reconstruction's method, RMSE and calibration.
void read_calibration(io::InFile& in, const std::string& path, EpisodeSummary& s) {
  std::vector<hsize_t> dims;
  s.recon = in.attr_string("recon");
  s.rmse = in.read_doubles("rmse", dims, 1);
  if (s.rmse.size() != s.e_map.size()) throw InputError(path + ": 'rmse' and 'e_map' differ in length");
  const auto uk = in.read_ints("uncertainty_k", dims, 1);
  const auto cov = in.read_doubles("coverage2", dims, 1);
  const auto nl = in.read_doubles("nlpd", dims, 1);
  if (cov.size() != uk.size() || nl.size() != uk.size())
    throw InputError(path + ": 'uncertainty_k', 'coverage2' and 'nlpd' differ in length");
  if (!uk.empty() && uk.back() == s.steps - 1) s.coverage2 = cov.back(), s.nlpd = nl.back();
  s.uncertainty_k = uk;
  s.coverage2_k = cov;
}
}  // namespace

EpisodeSummary read_episode_summary(const std::string& path) {
  io::InFile in(path, kEpisodeSchema, kEpisodeSchemaVersion);
  EpisodeSummary s;
  s.path = path;
  read_identity(in, path, s);
  read_series(in, path, s);
  if (in.has_attr("v_estimator")) read_estimates(in, path, s);
  if (in.has_attr("recon")) read_calibration(in, path, s);
  return s;
}

Frame read_final_reconstruction(const std::string& path) {
  io::InFile in(path, kEpisodeSchema, kEpisodeSchemaVersion);
  if (!in.has_dataset("recon_final"))
    throw InputError(path + ": no dataset 'recon_final' (an episode file of schema version 1: run episode-run again)");
  std::vector<hsize_t> dims;
  const std::vector<double> z = in.read_doubles("recon_final", dims, 2);
  const long long rows = in.attr_int("rows"), cols = in.attr_int("cols");
  if (static_cast<long long>(dims[0]) != rows || static_cast<long long>(dims[1]) != cols)
    throw InputError(path + ": 'recon_final' is " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) +
                     ", the grid " + std::to_string(rows) + "x" + std::to_string(cols));
  Frame f(rows, cols);
  std::copy(z.begin(), z.end(), f.data());
  return f;
}

}  // namespace adfield
