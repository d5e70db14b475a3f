#include <catch2/catch.hpp>

#include "episode/marginal_gate.hpp"

using namespace adfield;

namespace {
WindowEstimate candidate(double theta, double vx, double vy) {
  WindowEstimate e;
  e.method = Method::marginal;
  e.theta = theta;
  e.v = Vec2(vx, vy);
  return e;
}
}  // namespace

TEST_CASE("the marginal gate wants a likelihood margin and holds a contradiction until confirmed", "[episode]") {
  MarginalGate gate;
  int sd_calls = 0;
  // Laplace sd 0.02 in theta, 0.01 in v: a contradiction is a difference above 3 sqrt(2) sd.
  const MarginalGate::SdFn sd = [&](const FieldParams&) {
    ++sd_calls;
    return Eigen::Vector3d(0.02, 0.01, 0.01);
  };
  // No better than the parameters in use by 2 nats: refused, the gain on record.
  WindowEstimate e = candidate(1.0, 0.6, -0.8);
  gate.judge(e, 1.9, sd);
  CHECK_FALSE(e.accepted);
  CHECK(e.reason.find("1.9 nats above the parameters in use, need 2") != std::string::npos);
  CHECK_FALSE(gate.any_accepted());
  // Not a number (a failed likelihood) is no margin either.
  e = candidate(1.0, 0.6, -0.8);
  gate.judge(e, NAN, sd);
  CHECK_FALSE(e.accepted);
  // The first with the margin is accepted (and its sd taken once).
  e = candidate(1.0, 0.6, -0.8);
  gate.judge(e, 40.0, sd);
  CHECK(e.accepted);
  CHECK(sd_calls == 1);
  // Within 3 sqrt(2) sd (0.0424 in v): accepted.
  e = candidate(1.0, 0.63, -0.8);
  gate.judge(e, 5.0, sd);
  CHECK(e.accepted);
  // 0.2 away in vx (14 standard errors): held.
  e = candidate(1.0, 0.83, -0.8);
  gate.judge(e, 50.0, sd);
  CHECK_FALSE(e.accepted);
  CHECK(e.reason.find("held until the next estimate confirms it") != std::string::npos);
  // Another contradiction that does not confirm the held one replaces it ...
  e = candidate(1.3, 0.63, -0.8);
  gate.judge(e, 50.0, sd);
  CHECK_FALSE(e.accepted);
  // ... and the next one near it confirms it.
  e = candidate(1.31, 0.631, -0.8);
  gate.judge(e, 50.0, sd);
  CHECK(e.accepted);
  // Now the confirmed estimate is the reference: back at theta 1 is a contradiction.
  e = candidate(1.0, 0.63, -0.8);
  gate.judge(e, 50.0, sd);
  CHECK_FALSE(e.accepted);
  CHECK(sd_calls == 3);
}
