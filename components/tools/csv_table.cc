#include "components/tools/csv_table.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace skinwbc::tools {

namespace {
std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}
}  // namespace

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string f; std::getline(ss, f, ',');) out.push_back(trim(f));
  if (!s.empty() && s.back() == ',') out.push_back("");
  return out;
}

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  std::string list;
  for (const auto& c : columns) list += (list.empty() ? "" : ", ") + c;
  throw std::runtime_error(file + ": no column '" + name + "' (columns: " + list + ")");
}

Eigen::MatrixXd CsvTable::select(const std::vector<std::string>& names) const {
  Eigen::MatrixXd m(values.rows(), static_cast<Eigen::Index>(names.size()));
  for (std::size_t k = 0; k < names.size(); ++k) m.col(static_cast<Eigen::Index>(k)) = values.col(column(names[k]));
  return m;
}

CsvTable read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open CSV file");
  CsvTable t;
  t.file = path;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!trim(line).empty()) break;
  }
  if (trim(line).empty()) throw std::runtime_error(path + ": empty file (expected a header line)");
  t.columns = split_list(line);
  for (std::size_t i = 0; i < t.columns.size(); ++i) {
    if (t.columns[i].empty()) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": header column " +
                               std::to_string(i + 1) + " has no name");
    }
  }
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    const auto fields = split_list(line);
    if (fields.size() != t.columns.size()) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": " +
                               std::to_string(fields.size()) + " fields, expected " +
                               std::to_string(t.columns.size()) + " (as in the header)");
    }
    std::vector<double> row(fields.size());
    for (std::size_t i = 0; i < fields.size(); ++i) {
      errno = 0;
      char* end = nullptr;
      row[i] = std::strtod(fields[i].c_str(), &end);
      if (fields[i].empty() || *end != '\0' || errno == ERANGE || !std::isfinite(row[i])) {
        throw std::runtime_error(path + ":" + std::to_string(line_no) + ": column '" +
                                 t.columns[i] + "': '" + fields[i] + "' is not a finite number");
      }
    }
    rows.push_back(std::move(row));
  }
  if (rows.empty()) throw std::runtime_error(path + ": no data rows after the header");
  t.values.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(t.columns.size()));
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (std::size_t c = 0; c < t.columns.size(); ++c) {
      t.values(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = rows[r][c];
    }
  }
  return t;
}

}  // namespace skinwbc::tools
