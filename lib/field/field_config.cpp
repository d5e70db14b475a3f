#include "field/field_config.hpp"

#include <toml++/toml.h>
#include <fstream>
#include <set>
#include <sstream>

#include "common/errors.hpp"

namespace adfield {

namespace {

std::string where(const std::string& path, const toml::node& n) {
  std::ostringstream s;
  s << path << ":" << n.source().begin.line;
  return s.str();
}

void check_keys(const std::string& path, const toml::table& t, const std::string& section,
                const std::set<std::string>& allowed) {
  for (const auto& [key, node] : t) {
    if (!allowed.count(std::string(key.str())))
      throw InputError(where(path, node) + ": unknown key '" + (section.empty() ? "" : section + ".") +
                       std::string(key.str()) + "'");
  }
}

double get_number(const std::string& path, const toml::table& t, const char* key, double fallback,
                  const std::string& section) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  if (auto v = n->value<double>()) return *v;
  throw InputError(where(path, *n) + ": '" + section + "." + key + "' must be a number");
}

int get_int(const std::string& path, const toml::table& t, const char* key, int fallback, const std::string& section) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  if (auto v = n->value_exact<int64_t>()) return static_cast<int>(*v);
  throw InputError(where(path, *n) + ": '" + section + "." + key + "' must be an integer");
}

const toml::table* get_table(const std::string& path, const toml::table& t, const char* key) {
  const toml::node* n = t.get(key);
  if (!n) return nullptr;
  if (!n->is_table()) throw InputError(where(path, *n) + ": '" + key + "' must be a table");
  return n->as_table();
}

}  // namespace

void FieldConfig::validate(const std::string& where_s) const {
  const char* where = where_s.c_str();
  grid.validate(where);
  params.validate(where);
  require_finite_positive(where, "ts", ts);
  require_at_least(where, "steps", steps, 0);
  if (blobs.empty() && initial.empty())
    throw ParameterError(where_s + ": no initial condition: give at least one [[blob]] or --initial FILE:DATASET");
  for (const Blob& b : blobs) b.validate(where);
}

FieldConfig load_field_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open config file");
  toml::table root;
  try {
    root = toml::parse(in, path);
  } catch (const toml::parse_error& e) {
    throw InputError(path + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
  }
  FieldConfig cfg;
  check_keys(path, root, "", {"name", "grid", "time", "physics", "blob", "initial"});
  if (const toml::node* n = root.get("name")) {
    auto s = n->value<std::string>();
    if (!s) throw InputError(where(path, *n) + ": 'name' must be a string");
    cfg.name = *s;
  }
  if (const toml::table* g = get_table(path, root, "grid")) {
    check_keys(path, *g, "grid", {"rows", "cols", "dx"});
    cfg.grid.rows = get_int(path, *g, "rows", cfg.grid.rows, "grid");
    cfg.grid.cols = get_int(path, *g, "cols", cfg.grid.cols, "grid");
    cfg.grid.dx = get_number(path, *g, "dx", cfg.grid.dx, "grid");
  }
  if (const toml::table* t = get_table(path, root, "time")) {
    check_keys(path, *t, "time", {"ts", "steps"});
    cfg.ts = get_number(path, *t, "ts", cfg.ts, "time");
    cfg.steps = get_int(path, *t, "steps", cfg.steps, "time");
  }
  if (const toml::table* p = get_table(path, root, "physics")) {
    check_keys(path, *p, "physics", {"theta", "v"});
    cfg.params.theta = get_number(path, *p, "theta", cfg.params.theta, "physics");
    if (const toml::node* n = p->get("v")) {
      const toml::array* a = n->as_array();
      if (!a || a->size() != 2 || !(*a)[0].value<double>() || !(*a)[1].value<double>())
        throw InputError(where(path, *n) + ": 'physics.v' must be an array of two numbers [vx, vy]");
      cfg.params.v = Vec2(*(*a)[0].value<double>(), *(*a)[1].value<double>());
    }
  }
  if (const toml::node* n = root.get("blob")) {
    const toml::array* a = n->as_array();
    if (!a) throw InputError(where(path, *n) + ": 'blob' must be an array of tables ([[blob]])");
    for (const toml::node& e : *a) {
      const toml::table* b = e.as_table();
      if (!b) throw InputError(where(path, e) + ": each [[blob]] must be a table");
      check_keys(path, *b, "blob", {"row", "col", "amplitude", "sigma_row", "sigma_col"});
      for (const char* req : {"row", "col", "amplitude"})
        if (!b->get(req)) throw InputError(where(path, e) + ": [[blob]] is missing '" + req + "'");
      Blob blob;
      blob.row = get_number(path, *b, "row", 0, "blob");
      blob.col = get_number(path, *b, "col", 0, "blob");
      blob.amplitude = get_number(path, *b, "amplitude", 0, "blob");
      blob.sigma_row = get_number(path, *b, "sigma_row", blob.sigma_row, "blob");
      blob.sigma_col = get_number(path, *b, "sigma_col", blob.sigma_col, "blob");
      cfg.blobs.push_back(blob);
    }
  }
  if (const toml::table* i = get_table(path, root, "initial")) {
    check_keys(path, *i, "initial", {"source"});
    if (const toml::node* n = i->get("source")) {
      auto s = n->value<std::string>();
      if (!s) throw InputError(where(path, *n) + ": 'initial.source' must be a string \"FILE:DATASET\"");
      cfg.initial = *s;
    }
  }
  return cfg;
}

std::string to_toml(const FieldConfig& cfg) {
  toml::table root;
  root.insert("name", cfg.name);
  root.insert("grid", toml::table{{"rows", cfg.grid.rows}, {"cols", cfg.grid.cols}, {"dx", cfg.grid.dx}});
  root.insert("time", toml::table{{"ts", cfg.ts}, {"steps", cfg.steps}});
  root.insert("physics",
              toml::table{{"theta", cfg.params.theta}, {"v", toml::array{cfg.params.v.x(), cfg.params.v.y()}}});
  if (!cfg.initial.empty()) {
    root.insert("initial", toml::table{{"source", cfg.initial}});
  } else {
    toml::array blobs;
    for (const Blob& b : cfg.blobs)
      blobs.push_back(toml::table{{"row", b.row},
                                  {"col", b.col},
                                  {"amplitude", b.amplitude},
                                  {"sigma_row", b.sigma_row},
                                  {"sigma_col", b.sigma_col}});
    root.insert("blob", std::move(blobs));
  }
  std::ostringstream s;
  s << root << "\n";
  return s.str();
}

}  // namespace adfield
