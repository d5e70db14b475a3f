// The comparison table on disk: CSV for people and diffs (the committed regression references),
// HDF5 (schema adfield.comparison, docs/hdf5.md) for scripts; both read back by read_comparison.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/errors.hpp"
#include "episode/comparison.hpp"
#include "io/h5.hpp"

namespace adfield {

namespace {

constexpr const char* kSchema = "adfield.comparison";

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(s);
  while (std::getline(in, cell, sep)) out.push_back(cell);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

std::string join(const std::vector<ComparisonRow>& rows, std::string ComparisonRow::*field) {
  std::string s;
  for (const auto& r : rows) s += (s.empty() ? "" : "\n") + r.*field;
  return s;
}

double parse_number(const std::string& text, const std::string& where) {
  if (text == "nan" || text == "-nan") return NAN;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') throw InputError(where + ": '" + text + "' is not a number");
  return v;
}

std::vector<ComparisonRow> read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the comparison table");
  const auto& defs = comparison_metrics();
  std::string line;
  std::getline(in, line);
  std::string want = "field,planner,recon,n";
  for (const auto& d : defs) want += std::string(",") + d.name + "," + d.name + "_se";
  if (line != want)
    throw InputError(path + ": not a comparison table of this version (header differs from recon-eval's)");
  std::vector<ComparisonRow> rows;
  for (int lineno = 2; std::getline(in, line); ++lineno) {
    if (line.empty()) continue;
    const std::string where = path + ":" + std::to_string(lineno);
    const auto cells = split(line, ',');
    if (cells.size() != 4 + 2 * defs.size())
      throw InputError(where + ": " + std::to_string(cells.size()) + " columns, the header has " +
                       std::to_string(4 + 2 * defs.size()));
    ComparisonRow r;
    r.field = cells[0], r.planner = cells[1], r.recon = cells[2];
    r.n = static_cast<int>(parse_number(cells[3], where));
    for (size_t c = 0; c < defs.size(); ++c)
      r.m.push_back({parse_number(cells[4 + 2 * c], where), parse_number(cells[5 + 2 * c], where)});
    rows.push_back(std::move(r));
  }
  return rows;
}

std::vector<ComparisonRow> read_h5(const std::string& path) {
  io::InFile in(path, kSchema, 1);
  const auto fields = split(in.attr_string("fields"), '\n');
  const auto planners = split(in.attr_string("planners"), '\n');
  const auto recons = split(in.attr_string("recons"), '\n');
  std::vector<hsize_t> dims;
  const auto n = in.read_ints("n", dims, 1, 0, std::numeric_limits<int>::max());
  if (fields.size() != n.size() || planners.size() != n.size() || recons.size() != n.size())
    throw InputError(path + ": the row labels and 'n' differ in length");
  std::vector<ComparisonRow> rows(n.size());
  for (size_t i = 0; i < n.size(); ++i)
    rows[i].field = fields[i], rows[i].planner = planners[i], rows[i].recon = recons[i], rows[i].n = n[i];
  for (const auto& d : comparison_metrics()) {
    const auto v = in.read_doubles(d.name, dims, 1);
    const auto se = in.read_doubles(std::string(d.name) + "_se", dims, 1);
    if (v.size() != n.size() || se.size() != n.size())
      throw InputError(path + ": dataset '" + d.name + "' has another length than 'n'");
    for (size_t i = 0; i < n.size(); ++i) rows[i].m.push_back({v[i], se[i]});
  }
  return rows;
}

}  // namespace

void write_comparison_csv(const std::string& path, const std::vector<ComparisonRow>& rows) {
  const auto& defs = comparison_metrics();
  std::string text = "field,planner,recon,n";
  for (const auto& d : defs) text += std::string(",") + d.name + "," + d.name + "_se";
  text += "\n";
  char buf[64];
  for (const auto& r : rows) {
    text += r.field + "," + r.planner + "," + r.recon + "," + std::to_string(r.n);
    for (const auto& e : r.m) {
      std::snprintf(buf, sizeof buf, ",%.6g,%.3g", e.value, e.se);
      text += buf;
    }
    text += "\n";
  }
  io::write_text_atomic(path, text);
}

void write_comparison_h5(const std::string& path, const std::vector<ComparisonRow>& rows, const std::string& options) {
  io::OutFile out(path, kSchema, 1, "recon-eval");
  H5::Group& root = out.root();
  io::set_attr(root, "fields", join(rows, &ComparisonRow::field));
  io::set_attr(root, "planners", join(rows, &ComparisonRow::planner));
  io::set_attr(root, "recons", join(rows, &ComparisonRow::recon));
  io::set_attr(root, "options", options);
  const hsize_t R = rows.size();
  std::vector<long long> n;
  for (const auto& r : rows) n.push_back(r.n);
  io::write_ints(root, "n", n.data(), {R}, "episodes");
  const auto& defs = comparison_metrics();
  for (size_t c = 0; c < defs.size(); ++c) {
    std::vector<double> v, se;
    for (const auto& r : rows) v.push_back(r.m[c].value), se.push_back(r.m[c].se);
    io::write_doubles(root, defs[c].name, v.data(), {R}, "see docs/experiments.md (NaN: undefined for the row)");
    io::write_doubles(root, std::string(defs[c].name) + "_se", se.data(), {R}, "standard error over the episodes");
  }
  out.commit();
}

std::vector<ComparisonRow> read_comparison(const std::string& path) {
  const bool csv = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
  return csv ? read_csv(path) : read_h5(path);
}

}  // namespace adfield
