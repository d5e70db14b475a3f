#include "rl/mlp.hpp"

#include <cmath>

#include "common/errors.hpp"
#include "io/h5.hpp"

namespace adfield {

Eigen::VectorXf Mlp::q(const Obs& obs) const {
  Eigen::VectorXf x(3);
  x << obs[0], obs[1], obs[2];
  for (size_t l = 0; l < weight.size(); ++l) {
    x = weight[l] * x + bias[l];
    if (l + 1 < weight.size()) x = x.cwiseMax(0.0f);
  }
  return x;
}

int Mlp::greedy(const Obs& obs) const {
  const Eigen::VectorXf v = q(obs);
  Eigen::Index best = 0;
  v.maxCoeff(&best);
  return static_cast<int>(best);
}

void write_weights_file(const std::string& path, const Mlp& net, const WeightsMeta& meta, const std::string& tool) {
  io::OutFile out(path, kWeightsSchema, 1, tool);
  H5::Group& root = out.root();
  io::set_attr(root, "layers", static_cast<long long>(net.weight.size()));
  std::vector<double> widths = {static_cast<double>(net.inputs())};
  for (const auto& w : net.weight) widths.push_back(static_cast<double>(w.rows()));
  io::set_attr(root, "widths", widths);
  io::set_attr(root, "obs_scale", std::vector<double>(net.scale.scale.begin(), net.scale.scale.end()));
  io::set_attr(root, "obs", "z_c,dz_dx,dz_dy (scaled by obs_scale)");
  io::set_attr(root, "actions",
               "0 stay, 1 up, 2 down, 3 left, 4 right, 5 up_left, 6 up_right, 7 down_left, 8 down_right");
  io::set_attr(root, "preset", meta.preset);
  io::set_attr(root, "config", meta.config_toml);
  io::set_attr(root, "fields", meta.fields);
  io::set_attr(root, "seed", meta.seed);
  io::set_attr(root, "steps", meta.steps);
  io::set_attr(root, "episodes", meta.episodes);
  io::set_attr(root, "final_mean_return", meta.final_mean_return);
  io::set_attr(root, "grid", std::vector<double>{double(meta.grid.rows), double(meta.grid.cols), meta.grid.dx});
  for (size_t l = 0; l < net.weight.size(); ++l) {
    // Row-major [out][in] as float64 (exact copies of the float32 values).
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w = net.weight[l].cast<double>();
    const Eigen::VectorXd b = net.bias[l].cast<double>();
    const std::string name = "layer" + std::to_string(l);
    io::write_doubles(root, name + "_weight", w.data(),
                      {static_cast<hsize_t>(w.rows()), static_cast<hsize_t>(w.cols())}, "1");
    io::write_doubles(root, name + "_bias", b.data(), {static_cast<hsize_t>(b.size())}, "1");
  }
  out.commit();
}

Mlp read_weights_file(const std::string& path, WeightsMeta* meta) {
  io::InFile in(path, kWeightsSchema, 1);
  Mlp net;
  const long long layers = in.attr_int("layers");
  if (layers < 1 || layers > 64)
    throw InputError(path + ": 'layers' = " + std::to_string(layers) + " is not a network");
  const auto scale = in.attr_doubles("obs_scale");
  if (scale.size() != 3) throw InputError(path + ": 'obs_scale' must hold 3 values");
  for (int i = 0; i < 3; ++i)
    net.scale.scale[static_cast<size_t>(i)] = static_cast<float>(scale[static_cast<size_t>(i)]);
  long long prev = 3;
  for (long long l = 0; l < layers; ++l) {
    const std::string name = "layer" + std::to_string(l);
    std::vector<hsize_t> dw, db;
    const auto w = in.read_doubles(name + "_weight", dw, 2);
    const auto b = in.read_doubles(name + "_bias", db, 1);
    if (static_cast<long long>(dw[1]) != prev || db[0] != dw[0])
      throw InputError(path + ": " + name + " has shape [" + std::to_string(dw[0]) + "][" + std::to_string(dw[1]) +
                       "] with bias " + std::to_string(db[0]) + ", expected [" + "*][" + std::to_string(prev) + "]");
    for (double x : w)
      if (!std::isfinite(x)) throw InputError(path + ": " + name + "_weight holds NaN or Inf");
    net.weight.push_back(Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
                             w.data(), static_cast<Eigen::Index>(dw[0]), static_cast<Eigen::Index>(dw[1]))
                             .cast<float>());
    net.bias.push_back(Eigen::Map<const Eigen::VectorXd>(b.data(), static_cast<Eigen::Index>(db[0])).cast<float>());
    prev = static_cast<long long>(dw[0]);
  }
  if (prev != kNumActions)
    throw InputError(path + ": the network has " + std::to_string(prev) + " outputs, expected " +
                     std::to_string(kNumActions) + " actions");
  if (meta) {
    meta->preset = in.attr_string("preset");
    meta->config_toml = in.attr_string("config");
    meta->fields = in.attr_string("fields");
    meta->seed = in.attr_int("seed");
    meta->steps = in.attr_int("steps");
    meta->episodes = in.attr_int("episodes");
    meta->final_mean_return = in.attr_double("final_mean_return");
    const auto g = in.attr_doubles("grid");
    if (g.size() != 3) throw InputError(path + ": attribute 'grid' must hold rows, cols, dx");
    meta->grid = Grid{io::whole_number(g[0], path + ": attribute 'grid' (rows)"),
                      io::whole_number(g[1], path + ": attribute 'grid' (cols)"), g[2]};
  }
  return net;
}

}  // namespace adfield
