#include "recon/smoother_params.hpp"

#include <string>

#include "common/errors.hpp"

namespace adfield {

void SmootherParams::validate(const char* where) const {
  require_finite_positive(where, "prior-length", length);
  require_finite_positive(where, "prior-amplitude", amplitude);
  require_finite_positive(where, "smoother length_min", length_min);
  require_finite_positive(where, "prior-amplitude-min", amplitude_min);
  require_finite(where, "smoother length_max", length_max);
  require_finite(where, "smoother amplitude_max", amplitude_max);
  if (amplitude_max < amplitude_min)
    throw ParameterError(where, "prior-amplitude-min",
                         "must be at most the amplitude's upper search bound " + fmt_num(amplitude_max) + " (got " +
                             fmt_num(amplitude_min) + ")");
  if (length_max < length_min) throw ParameterError(std::string(where) + ": smoother bounds need min <= max");
  require_at_least(where, "prior-fit-measurements", fit_max_measurements, 8);
  require_at_least(where, "polish-measurements", polish_max_measurements, 0);
  require_at_least(where, "final-polish-measurements", final_polish_max_measurements, 0);
  require_finite_nonnegative(where, "sd-floor", sd_floor_fraction);
  require_finite_nonnegative(where, "sd-plume-gain", sd_plume_gain);
  require_finite_positive(where, "sd-background", sd_background);
  require_at_least(where, "variance-stride", variance_stride, 0);
  require_finite_nonnegative(where, "smoother nugget", nugget);
  require_finite_nonnegative(where, "smoother fit_tolerance", fit_tolerance);
  require_finite_nonnegative(where, "smoother model_sd", model_sd);
  require_finite_positive(where, "smoother model_sd_min", model_sd_min);
  require_finite(where, "smoother model_sd_max", model_sd_max);
  require_finite_nonnegative(where, "prior-memory", memory);
  require_finite_nonnegative(where, "prior-amplitude-data-max", amplitude_data_max);
  require_finite_positive(where, "smoother memory_min", memory_min);
  require_finite(where, "smoother memory_max", memory_max);
  if (memory_max < memory_min) throw ParameterError(std::string(where) + ": smoother bounds need min <= max");
  if (model_sd_max < model_sd_min) throw ParameterError(std::string(where) + ": smoother bounds need min <= max");
}

}  // namespace adfield
