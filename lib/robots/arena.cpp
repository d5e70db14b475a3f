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

/// Work allowed for the edge-crossing test: pairs of edges sharing a grid cell (about a second).
constexpr uint64_t kMaxCellPairs = 200000000;

std::string polygon_name(size_t k) { return k == 0 ? "outline" : "obstacle " + std::to_string(k); }

/// The checks of one polygon on its own: vertices, closure, no repeated vertex.
void check_vertices(const std::vector<V>& poly, size_t k, const ArenaSource& src) {
  const std::string name = polygon_name(k);
  if (poly.size() < 4)
    throw ParameterError(src.at(k, 0) + ": " + name +
                         ": a polygon needs at least 3 vertices and the first repeated at the end (got " +
                         std::to_string(poly.size()) + " points)");
  for (size_t i = 0; i < poly.size(); ++i) {
    if (!poly[i].allFinite())
      throw ParameterError(src.at(k, i) + ": " + name + ": vertex " + std::to_string(i + 1) + " is not finite");
    if (poly[i].cwiseAbs().maxCoeff() > kMaxArenaCoordinate)
      throw ParameterError(src.at(k, i) + ": " + name + ": vertex " + std::to_string(i + 1) + " lies beyond " +
                           fmt_num(kMaxArenaCoordinate) + " m of the origin");
  }
  if (poly.front() != poly.back())
    throw ParameterError(src.at(k, poly.size() - 1) + ": " + name + ": not a closed polygon: the last vertex (" +
                         fmt_num(poly.back().x()) + ", " + fmt_num(poly.back().y()) + ") must repeat the first (" +
                         fmt_num(poly.front().x()) + ", " + fmt_num(poly.front().y()) + ")");
  for (size_t i = 0; i + 1 < poly.size(); ++i)
    if (poly[i] == poly[i + 1])
      throw ParameterError(src.at(k, i + 1) + ": " + name + ": vertex " + std::to_string(i + 2) +
                           " repeats the one before");
}

double signed_area(const std::vector<V>& poly) {
  double area = 0;
  for (size_t i = 0; i + 1 < poly.size(); ++i) area += cross(poly[i], poly[i + 1]);
  return area / 2;
}

}  // namespace

std::string ArenaSource::at(size_t k, size_t v) const {
  if (k < lines.size() && v < lines[k].size()) return where + ":" + std::to_string(lines[k][v]);
  return where;
}

Arena::Arena(std::vector<V> outline, std::vector<std::vector<V>> obstacles, double cell, std::string name,
             const ArenaSource& src)
    : outline_(std::move(outline)), obstacles_(std::move(obstacles)), cell_(cell), name_(std::move(name)) {
  // The size first: the work after it grows with the vertices (linearly when the walls spread
  // over their box; see WallGrid).
  size_t vertices = outline_.size();
  for (const auto& o : obstacles_) vertices += o.size();
  if (vertices > kMaxArenaVertices)
    throw ParameterError(src.where + ": " + std::to_string(vertices) + " vertices, more than the " +
                         std::to_string(kMaxArenaVertices) + " an arena may have (simplify the polygons)");
  require_finite_positive(src.where.c_str(), "cell", cell_);
  std::vector<Segment> walls;
  std::vector<uint32_t> edge_of;  // per wall: its edge number in its polygon
  auto add = [&](const std::vector<V>& poly, size_t k) {
    check_vertices(poly, k, src);
    for (size_t i = 0; i + 1 < poly.size(); ++i) {
      walls.push_back({poly[i], poly[i + 1]});
      polygon_of_.push_back(static_cast<uint32_t>(k));
      edge_of.push_back(static_cast<uint32_t>(i));
    }
  };
  add(outline_, 0);
  for (size_t k = 0; k < obstacles_.size(); ++k) add(obstacles_[k], k + 1);
  grid_ = WallGrid(std::move(walls));
  check_crossings(edge_of, src);
  for (size_t k = 0; k <= obstacles_.size(); ++k)
    if (std::abs(signed_area(k ? obstacles_[k - 1] : outline_)) < 1e-12)
      throw ParameterError(src.at(k, 0) + ": " + polygon_name(k) + ": the polygon has no area");
  // No edge meets another polygon's, so an obstacle is inside the outline when one vertex is.
  for (size_t k = 1; k <= obstacles_.size(); ++k)
    if (!inside_outline(obstacles_[k - 1].front()))
      throw ParameterError(src.at(k, 0) + ": " + polygon_name(k) + ": lies outside the outline");
}

void Arena::check_crossings(const std::vector<uint32_t>& edge_of, const ArenaSource& src) const {
  const uint64_t pairs = grid_.cell_pairs();
  if (pairs > kMaxCellPairs)
    throw ParameterError(src.where + ": the walls are too crowded to check: " + std::to_string(pairs) +
                         " pairs of edges share a cell of the wall grid (at most " + std::to_string(kMaxCellPairs) +
                         ")");
  const std::vector<Segment>& w = grid_.walls();
  auto edges = [&](uint32_t k) { return k ? obstacles_[k - 1].size() - 1 : outline_.size() - 1; };
  for (int cy = 0; cy < grid_.rows(); ++cy)
    for (int cx = 0; cx < grid_.columns(); ++cx)
      for (const uint32_t* i = grid_.cell_begin(cx, cy); i != grid_.cell_end(cx, cy); ++i)
        for (const uint32_t* j = i + 1; j != grid_.cell_end(cx, cy); ++j) {
          const uint32_t a = std::min(*i, *j), b = std::max(*i, *j);
          const uint32_t pa = polygon_of_[a], pb = polygon_of_[b], ea = edge_of[a], eb = edge_of[b];
          if (pa == pb && (eb == ea + 1 || (ea == 0 && eb + 1 == edges(pa)))) continue;  // neighbours share a vertex
          if (!segments_meet(w[a].a, w[a].b, w[b].a, w[b].b)) continue;
          if (pa == pb)
            throw ParameterError(src.at(pb, eb) + ": " + polygon_name(pb) + ": edges " + std::to_string(ea + 1) +
                                 " and " + std::to_string(eb + 1) + " cross (the polygon must be simple)");
          throw ParameterError(src.at(pb, eb) + ": " + polygon_name(pb) + ": edge " + std::to_string(eb + 1) +
                               " meets edge " + std::to_string(ea + 1) + " of " + (pa ? "" : "the ") +
                               polygon_name(pa) + " (obstacles must lie inside the outline, apart from each other)");
        }
}

bool Arena::inside_outline(const V& p) const {
  bool in = false;
  grid_.crossings_right(p, 0, static_cast<uint32_t>(outline_.size() - 1), [&](uint32_t) { in = !in; });
  return in;
}

double Arena::distance_to_walls(const V& p) const {
  double d = std::numeric_limits<double>::infinity();
  for (const Segment& s : walls()) d = std::min(d, segment_distance(p, s));
  return d;
}

bool Arena::free(const V& p, double clearance) const {
  if (!p.allFinite() || !inside_outline(p)) return false;
  // Inside an obstacle: an odd number of its edges cross the ray to the right.
  std::vector<uint32_t> crossed;
  grid_.crossings_right(p, static_cast<uint32_t>(outline_.size() - 1), static_cast<uint32_t>(walls().size()),
                        [&](uint32_t i) { crossed.push_back(polygon_of_[i]); });
  std::sort(crossed.begin(), crossed.end());
  for (size_t i = 0; i < crossed.size();) {
    size_t j = i;
    while (j < crossed.size() && crossed[j] == crossed[i]) ++j;
    if ((j - i) % 2 == 1) return false;
    i = j;
  }
  return grid_.nearest(p, clearance).second >= clearance;
}

double Arena::raycast(const V& origin, double angle, double max_range) const {
  return grid_.raycast(origin, V(std::cos(angle), std::sin(angle)), max_range);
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

/// The points of an [[x, y], ...] array, each with its line (appended to lines).
std::vector<V> read_points(const toml::node& n, const std::string& source, const std::string& label,
                           std::vector<int>& lines) {
  const std::string where = source + ":" + std::to_string(n.source().begin.line) + ": " + label;
  const toml::array* a = n.as_array();
  if (!a) throw InputError(where + ": expected an array of [x, y] points");
  if (a->size() > kMaxArenaVertices)
    throw InputError(where + ": " + std::to_string(a->size()) + " points, more than the " +
                     std::to_string(kMaxArenaVertices) + " an arena may have (simplify the polygons)");
  std::vector<V> out;
  out.reserve(a->size());
  for (const toml::node& p : *a) {
    const std::string here = source + ":" + std::to_string(p.source().begin.line) + ": " + label;
    const toml::array* xy = p.as_array();
    if (!xy || xy->size() != 2) throw InputError(here + ": every point must be [x, y]");
    const auto x = (*xy)[0].value<double>(), y = (*xy)[1].value<double>();
    if (!x || !y) throw InputError(here + ": every point must be two numbers [x, y]");
    out.emplace_back(*x, *y);
    lines.push_back(static_cast<int>(p.source().begin.line));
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
  ArenaSource src{source, {{}}};
  const std::vector<V> outline_points = read_points(*outline, source, "outline", src.lines[0]);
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
      src.lines.emplace_back();
      obstacles.push_back(read_points(*ot->get("points"), source, "obstacle.points", src.lines.back()));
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
    return Arena(outline_points, std::move(obstacles), cell, name, src);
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
