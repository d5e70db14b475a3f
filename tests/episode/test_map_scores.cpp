// A map's scores against the truth (map_scores.hpp), against values worked out by hand.
#include <catch2/catch.hpp>
#include <cmath>

#include "episode/map_scores.hpp"

using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace adfield {

namespace {
constexpr double kTwoPi = 6.283185307179586477;
}  // namespace

TEST_CASE("map_rmse is the root mean square over every cell", "[episode]") {
  Frame z = Frame::Zero(4, 5), zh = Frame::Zero(4, 5);
  zh(0, 0) = 3.0;  // the ring counts here
  zh(2, 2) = 4.0;
  CHECK_THAT(map_rmse(z, zh), WithinRel(std::sqrt(25.0 / 20.0), 1e-15));
}

TEST_CASE("map_calibration counts the interior cells within 1, 2 and 3 sd and their NLPD", "[episode]") {
  // 6 x 6: 16 interior cells, errors 0.5, 1.5, 2.5 and 3.5 sd four times each (the ring's huge
  // errors must not count).
  Frame z = Frame::Zero(6, 6), mu = Frame::Constant(6, 6, 100.0), sd = Frame::Constant(6, 6, 2.0);
  const double e[4] = {0.5, 1.5, 2.5, 3.5};
  int i = 0;
  double nl = 0;
  for (int r = 1; r < 5; ++r)
    for (int c = 1; c < 5; ++c, ++i) {
      const double u = e[i % 4] * (i % 2 ? -1.0 : 1.0);
      mu(r, c) = -u * 2.0;
      nl += 0.5 * std::log(kTwoPi) + std::log(2.0) + 0.5 * u * u;
    }
  std::array<double, 3> cover{};
  double nlpd = 0;
  map_calibration(z, mu, sd, cover, nlpd);
  CHECK_THAT(cover[0], WithinAbs(0.25, 1e-15));
  CHECK_THAT(cover[1], WithinAbs(0.50, 1e-15));
  CHECK_THAT(cover[2], WithinAbs(0.75, 1e-15));
  CHECK_THAT(nlpd, WithinRel(nl / 16.0, 1e-14));
  // An sd of 0 is floored at 1e-6: an exact mean is then inside every interval.
  sd.setZero();
  mu = z;
  map_calibration(z, mu, sd, cover, nlpd);
  CHECK(cover[0] == 1.0);
  CHECK_THAT(nlpd, WithinRel(0.5 * std::log(kTwoPi) + std::log(1e-6), 1e-14));
  // No interior: NaN.
  map_calibration(Frame::Zero(2, 2), Frame::Zero(2, 2), Frame::Ones(2, 2), cover, nlpd);
  CHECK(std::isnan(cover[1]));
  CHECK(std::isnan(nlpd));
}

}  // namespace adfield
