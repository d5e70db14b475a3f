#include "robots/arena.hpp"

#include <sys/stat.h>
#include <toml++/toml.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/errors.hpp"

namespace adfield {

namespace {

using V = Eigen::Vector2d;

double cross(const V& a, const V& b) { return a.x() * b.y() - a.y() * b.x(); }

/// Proper or touching intersection of segments pq and rs.
bool segments_meet(const V& p, const V& q, const V& r, const V& s) {
  const double d1 = cross(q - p, r - p), d2 = cross(q - p, s - p), d3 = cross(s - r, p - r), d4 = cross(s - r, q - r);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  auto on = [](const V& a, const V& b, const V& c, double d) {  // c on segment ab, given collinear
    return d == 0 && std::min(a.x(), b.x()) <= c.x() && c.x() <= std::max(a.x(), b.x()) &&
           std::min(a.y(), b.y()) <= c.y() && c.y() <= std::max(a.y(), b.y());
  };
  return on(p, q, r, d1) || on(p, q, s, d2) || on(r, s, p, d3) || on(r, s, q, d4);
}

/// Crossing-number test; the polygon is closed (last == first).
bool inside(const std::vector<V>& poly, const V& p) {
  bool in = false;
  for (size_t i = 0; i + 1 < poly.size(); ++i) {
    const V& a = poly[i];
    const V& b = poly[i + 1];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y()))
      in = !in;
  }
  return in;
}

void check_polygon(const std::vector<V>& poly, const std::string& where) {
  if (poly.size() < 4)
    throw ParameterError(where + ": a polygon needs at least 3 vertices and the first repeated at the end (got " +
                         std::to_string(poly.size()) + " points)");
  for (const V& p : poly)
    if (!p.allFinite()) throw ParameterError(where + ": a vertex is not finite");
  if (poly.front() != poly.back())
    throw ParameterError(where + ": not a closed polygon: the last vertex (" + fmt_num(poly.back().x()) + ", " +
                         fmt_num(poly.back().y()) + ") must repeat the first (" + fmt_num(poly.front().x()) + ", " +
                         fmt_num(poly.front().y()) + ")");
  const size_t n = poly.size() - 1;  // edges
  double area = 0;
  for (size_t i = 0; i < n; ++i) {
    area += cross(poly[i], poly[i + 1]);
    if (poly[i] == poly[i + 1])
      throw ParameterError(where + ": vertex " + std::to_string(i + 1) + " repeats the one before");
  }
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // neighbours share a vertex
      if (segments_meet(poly[i], poly[i + 1], poly[j], poly[j + 1]))
        throw ParameterError(where + ": edges " + std::to_string(i + 1) + " and " + std::to_string(j + 1) +
                             " cross (the polygon must be simple)");
    }
  if (std::abs(area) < 1e-12) throw ParameterError(where + ": the polygon has no area");
}

}  // namespace

Arena::Arena(std::vector<V> outline, std::vector<std::vector<V>> obstacles, double cell, std::string name,
             const std::string& where)
    : outline_(std::move(outline)), obstacles_(std::move(obstacles)), cell_(cell), name_(std::move(name)) {
  require_finite_positive(where.c_str(), "cell", cell_);
  check_polygon(outline_, where + ": outline");
  for (size_t i = 0; i < obstacles_.size(); ++i) {
    const std::string w = where + ": obstacle " + std::to_string(i + 1);
    check_polygon(obstacles_[i], w);
    for (const V& p : obstacles_[i])
      if (!inside(outline_, p)) throw ParameterError(w + ": a vertex lies outside the outline");
  }
  auto add = [&](const std::vector<V>& poly) {
    for (size_t i = 0; i + 1 < poly.size(); ++i) walls_.push_back({poly[i], poly[i + 1]});
  };
  add(outline_);
  for (const auto& o : obstacles_) add(o);
}

double segment_distance(const Eigen::Vector2d& p, const Segment& s) {
  const Eigen::Vector2d d = s.b - s.a;
  const double t = std::clamp((p - s.a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (s.a + t * d - p).norm();
}

double Arena::distance_to_walls(const V& p) const {
  double d = std::numeric_limits<double>::infinity();
  for (const Segment& s : walls_) d = std::min(d, segment_distance(p, s));
  return d;
}

bool Arena::free(const V& p, double clearance) const {
  if (!p.allFinite() || !inside(outline_, p)) return false;
  for (const auto& o : obstacles_)
    if (inside(o, p)) return false;
  return distance_to_walls(p) >= clearance;
}

double Arena::raycast(const V& origin, double angle, double max_range) const {
  const V d(std::cos(angle), std::sin(angle));
  double best = std::numeric_limits<double>::infinity();
  for (const Segment& s : walls_) {
    const V e = s.b - s.a;
    const double den = cross(d, e);
    if (std::abs(den) < 1e-15) continue;  // parallel
    const V w = s.a - origin;
    const double t = cross(w, e) / den;  // along the ray
    const double u = cross(w, d) / den;  // along the segment
    if (t >= 0 && u >= 0 && u <= 1 && t < best) best = t;
  }
  return best <= max_range ? best : std::numeric_limits<double>::infinity();
}

std::string Arena::to_toml() const {
  std::ostringstream s;
  s.precision(17);
  auto poly = [&](const std::vector<V>& p) {
    s << "[";
    for (size_t i = 0; i < p.size(); ++i) s << (i ? ", " : "") << "[" << p[i].x() << ", " << p[i].y() << "]";
    s << "]\n";
  };
  s << "name = \"" << name_ << "\"\ncell = " << cell_ << "\noutline = ";
  poly(outline_);
  for (const auto& o : obstacles_) {
    s << "\n[[obstacle]]\npoints = ";
    poly(o);
  }
  return s.str();
}

namespace {

std::vector<V> read_points(const toml::node& n, const std::string& where) {
  const toml::array* a = n.as_array();
  if (!a) throw InputError(where + ": expected an array of [x, y] points");
  std::vector<V> out;
  for (const toml::node& p : *a) {
    const toml::array* xy = p.as_array();
    if (!xy || xy->size() != 2) throw InputError(where + ": every point must be [x, y]");
    const auto x = (*xy)[0].value<double>(), y = (*xy)[1].value<double>();
    if (!x || !y) throw InputError(where + ": every point must be two numbers [x, y]");
    out.emplace_back(*x, *y);
  }
  return out;
}

std::string at(const std::string& source, const toml::node& n) {
  return source + ":" + std::to_string(n.source().begin.line);
}

}  // namespace

Arena parse_arena(const std::string& text, const std::string& source) {
  toml::table t;
  try {
    t = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(source + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
  }
  for (const auto& [key, node] : t) {
    const std::string k(key.str());
    if (k != "name" && k != "cell" && k != "outline" && k != "obstacle")
      throw InputError(at(source, node) + ": unknown key '" + k + "' (name, cell, outline, [[obstacle]])");
  }
  const toml::node* outline = t.get("outline");
  if (!outline) throw InputError(source + ": no 'outline' (the walls as a closed list of [x, y] points, metres)");
  std::vector<std::vector<V>> obstacles;
  if (const toml::node* o = t.get("obstacle")) {
    const toml::array* arr = o->as_array();
    if (!arr) throw InputError(at(source, *o) + ": 'obstacle' must be an array of tables ([[obstacle]])");
    for (const toml::node& ob : *arr) {
      const toml::table* ot = ob.as_table();
      if (!ot || !ot->get("points")) throw InputError(at(source, ob) + ": every [[obstacle]] needs 'points'");
      for (const auto& [key, node] : *ot)
        if (key.str() != "points")
          throw InputError(at(source, node) + ": unknown key 'obstacle." + std::string(key.str()) + "'");
      obstacles.push_back(read_points(*ot->get("points"), at(source, ob) + ": obstacle.points"));
    }
  }
  double cell = 0.05;
  if (const toml::node* c = t.get("cell")) {
    const auto v = c->value<double>();
    if (!v) throw InputError(at(source, *c) + ": 'cell' must be a number (metres per field cell)");
    cell = *v;
  }
  std::string name = "arena";
  if (const toml::node* nm = t.get("name")) {
    const auto v = nm->value<std::string>();
    if (!v) throw InputError(at(source, *nm) + ": 'name' must be a string");
    name = *v;
  }
  try {
    return Arena(read_points(*outline, at(source, *outline) + ": outline"), std::move(obstacles), cell, name, source);
  } catch (const ParameterError& e) {
    throw InputError(e.what());  // a bad polygon is a bad file
  }
}

Arena read_arena_file(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) throw InputError(path + ": " + std::strerror(errno));
  // An ifstream opens a directory and reads nothing from it: say what it is instead of "no outline".
  if (S_ISDIR(st.st_mode)) throw InputError(path + ": is a directory, not an arena file (configs/arena-*.toml)");
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the arena file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_arena(ss.str(), path);
}

}  // namespace adfield
