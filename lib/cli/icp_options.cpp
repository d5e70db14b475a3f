#include "cli/icp_options.hpp"

namespace adfield::cli {

void add_icp_options(CLI::App& app, IcpParams& p) {
  app.add_option("--icp-max-iterations", p.max_iterations, "ICP iteration cap (reaching it is a failure)")
      ->capture_default_str()
      ->group("icp");
  app.add_option("--icp-max-correspondence", p.max_correspondence, "m: ICP's first outlier gate")
      ->capture_default_str()
      ->group("icp");
  app.add_option("--icp-min-correspondence", p.min_correspondence, "m: the gate never shrinks below this")
      ->capture_default_str()
      ->group("icp");
  app.add_option("--icp-min-points", p.min_points, "valid beams a scan needs before ICP tries it")
      ->capture_default_str()
      ->group("icp");
  app.add_option("--icp-max-jump", p.max_jump, "m: a match further than this from the odometry guess is a failure")
      ->capture_default_str()
      ->group("icp");
}

}  // namespace adfield::cli
