#pragma once
/// @file
/// Reading skinwbc's versioned text model files (GP experts, gating
/// classifiers, ...): one record per line, `key v_1 ... v_n`, blank lines and
/// `#` comments skipped. Every error is a std::runtime_error that names the
/// file and the line and says what was expected against what was found.

#include <fstream>
#include <string>
#include <vector>

namespace skinwbc::common {

class TextModelReader {
 public:
  /// Throws "file P: cannot open for reading".
  explicit TextModelReader(const std::string& path);

  const std::string& path() const { return path_; }
  int line() const { return line_no_; }

  /// Throws "file P, line N: what".
  [[noreturn]] void fail(const std::string& what) const;

  /// The next non-comment line split into tokens; at end of file fails with
  /// "unexpected end of file (truncated?), expected <expecting>".
  std::vector<std::string> next(const std::string& expecting);

  double to_double(const std::string& s) const;  ///< finite, else fails
  long to_int(const std::string& s) const;       ///< a whole integer, else fails

  /// The line `key v_1 ... v_count`: its tokens after the key. Fails naming
  /// the key if the line has another key or another number of values.
  std::vector<std::string> keyed(const std::string& key, std::size_t count);
  /// keyed() read as finite numbers.
  std::vector<double> doubles(const std::string& key, std::size_t count);
  /// The line `key N` with N in [min, max].
  long count(const std::string& key, long min, long max);

 private:
  std::string path_;
  std::ifstream in_;
  int line_no_ = 0;
};

/// `v` with 17 significant digits: reads back bit-identical.
std::string format_exact(double v);

}  // namespace skinwbc::common
