#pragma once
// The identification table's rows of one refresh (episode_loop.cpp's identify stage): the window
// estimators over the planner's window, and the RLS estimators as rows of the same table.
#include <vector>

#include "episode/episode.hpp"

namespace adfield {

/// The window estimators (eq. 21, the peak, spacetime) over steps k0..k of track, appended to
/// estimates. The spacetime search starts from the peak estimate when it passed its gate, else
/// from the last accepted spacetime estimate in estimates, else from a neutral point.
void window_estimates(const Track& track, int k0, int k, const FieldSeries& field, const EpisodeParams& p,
                      std::vector<WindowEstimate>& estimates);

/// The RLS estimators (joint and source) at step k as two rows appended to out, each accepted when
/// it has p.identify_after samples at rest and lies within the estimators' bounds.
void rls_rows(const Estimates& est, int k, const EpisodeParams& p, std::vector<WindowEstimate>& out);

}  // namespace adfield
