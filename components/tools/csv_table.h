#pragma once
/// @file
/// Numeric CSV tables for training data: a header line of column names,
/// then one row of numbers per line. Errors name the file, the line and the
/// column ("data.csv:17: column 'fz': 'abc' is not a number").

#include <Eigen/Dense>

#include <string>
#include <vector>

namespace skinwbc::tools {

struct CsvTable {
  std::string file;
  std::vector<std::string> columns;
  Eigen::MatrixXd values;  // rows × columns

  /// Index of `name`; throws std::runtime_error listing the columns there are.
  int column(const std::string& name) const;
  /// The named columns, in that order, as a matrix.
  Eigen::MatrixXd select(const std::vector<std::string>& names) const;
};

/// Throws std::runtime_error on a missing file, an empty table, a row with
/// another number of fields than the header, or a field that is not a
/// finite number.
CsvTable read_csv(const std::string& path);

/// "a,b,c" -> {"a", "b", "c"}.
std::vector<std::string> split_list(const std::string& s);

}  // namespace skinwbc::tools
