#pragma once
// The ICP options diffdrive-sim and icp-localize share, declared once (docs/cli.md).
#include <CLI/CLI.hpp>

#include "localization/icp.hpp"

namespace adfield::cli {

/// Adds --icp-max-iterations, --icp-max-correspondence, --icp-min-correspondence,
/// --icp-min-points and --icp-max-jump, bound to p, in the option group "icp".
void add_icp_options(CLI::App& app, IcpParams& p);

}  // namespace adfield::cli
