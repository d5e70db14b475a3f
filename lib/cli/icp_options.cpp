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
  app.add_option("--icp-fit-distance", p.fit_distance, "m: a beam this close to a wall at the result fits the map")
      ->capture_default_str()
      ->group("icp");
  app.add_option("--icp-min-fit-share", p.min_fit_share,
                 "a match with fewer fitting beams than this share is 'poor_fit' and falls back to odometry "
                 "(0 never; the right map fits about 0.8 of the beams, docs/hifi.md)")
      ->capture_default_str()
      ->group("icp");
}

}  // namespace adfield::cli
