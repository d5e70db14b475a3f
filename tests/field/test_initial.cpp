#include <catch2/catch.hpp>
#include <cmath>

#include "common/errors.hpp"
#include "field/initial.hpp"

using namespace adfield;

TEST_CASE("Gaussian blobs have their amplitude, widths and a zero boundary", "[field]") {
  const Grid g{100, 100, 0.8};
  const Frame z = gaussian_blobs(g, {{30, 40, 20.0, 10, 14}, {80, 80, 5.0, 3, 3}});
  CHECK(z(30, 40) == Approx(20.0 + 5.0 * std::exp(-(50.0 * 50 / 18 + 40.0 * 40 / 18))));
  CHECK(z(40, 40) == Approx(20.0 * std::exp(-0.5)).epsilon(1e-6));  // one sigma_row away
  CHECK(z(30, 54) == Approx(20.0 * std::exp(-0.5)).epsilon(1e-6));  // one sigma_col away
  CHECK(z.row(0).abs().maxCoeff() == 0.0);
  CHECK(z.col(99).abs().maxCoeff() == 0.0);
  CHECK_THROWS_AS(gaussian_blobs(g, {{30, 40, 20.0, 0.0, 14}}), ParameterError);
}

TEST_CASE("bilinear resampling keeps corners and linear functions", "[field]") {
  Frame src(5, 9);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 9; ++c) src(r, c) = 2.0 * r - 0.5 * c + 1.0;
  const Frame out = resample_bilinear(src, 17, 33);
  CHECK(out(0, 0) == Approx(src(0, 0)));
  CHECK(out(16, 32) == Approx(src(4, 8)));
  // A linear function is reproduced exactly by bilinear interpolation.
  for (int r = 0; r < 17; ++r)
    for (int c = 0; c < 33; ++c) {
      const double sr = r * 4.0 / 16.0, sc = c * 8.0 / 32.0;
      REQUIRE(out(r, c) == Approx(2.0 * sr - 0.5 * sc + 1.0).margin(1e-12));
    }
  CHECK((resample_bilinear(src, 5, 9) - src).abs().maxCoeff() == 0.0);
}
