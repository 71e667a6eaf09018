#include "components/gp/gp_model_file.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace skinwbc::gp {
namespace {

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void write_row(std::ostream& os, const char* key, const double* v, Eigen::Index count,
               Eigen::Index stride = 1) {
  os << key;
  for (Eigen::Index i = 0; i < count; ++i) os << ' ' << fmt(v[i * stride]);
  os << '\n';
}

/// Line reader that skips blank and '#' lines and reports file:line errors.
class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path), in_(path) {
    if (!in_) throw std::runtime_error("file " + path_ + ": cannot open for reading");
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("file " + path_ + ", line " + std::to_string(line_no_) + ": " + what);
  }
  const std::string& path() const { return path_; }

  /// Next non-comment line split into tokens; fails at end of file.
  std::vector<std::string> next(const char* expecting) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      const auto first = line.find_first_not_of(" \t\r");
      if (first == std::string::npos || line[first] == '#') continue;
      std::istringstream ss(line);
      std::vector<std::string> tokens;
      for (std::string t; ss >> t;) tokens.push_back(t);
      return tokens;
    }
    ++line_no_;
    fail(std::string("unexpected end of file (truncated?), expected ") + expecting);
  }

  double to_double(const std::string& s) const {
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
      fail("'" + s + "' is not a finite number");
    return v;
  }

  long to_int(const std::string& s) const {
    errno = 0;
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (end == s.c_str() || *end != '\0' || errno == ERANGE) fail("'" + s + "' is not an integer");
    return v;
  }

  /// Line "key v_1 … v_count".
  std::vector<double> values(const char* key, Eigen::Index count) {
    const auto t = next(key);
    if (t[0] != key) fail(std::string("expected '") + key + "', got '" + t[0] + "'");
    if (static_cast<Eigen::Index>(t.size()) - 1 != count) {
      fail(std::string("'") + key + "' has " + std::to_string(t.size() - 1) + " values, expected " +
           std::to_string(count));
    }
    std::vector<double> v;
    for (std::size_t i = 1; i < t.size(); ++i) v.push_back(to_double(t[i]));
    return v;
  }

  /// Line "key N" with N >= min.
  long count(const char* key, long min) {
    const auto t = next(key);
    if (t[0] != key || t.size() != 2)
      fail(std::string("expected '") + key + " <count>', got '" + t[0] + "'");
    const long v = to_int(t[1]);
    if (v < min) fail(std::string(key) + " " + std::to_string(v) + " must be >= " + std::to_string(min));
    return v;
  }

  Eigen::VectorXd vector(const char* key, Eigen::Index count) {
    const auto v = values(key, count);
    return Eigen::Map<const Eigen::VectorXd>(v.data(), count);
  }

 private:
  std::string path_;
  std::ifstream in_;
  int line_no_ = 0;
};

}  // namespace

void save_model(const GpModel& model, const std::string& path) {
  const GpModelParts& m = model.parts();
  const Eigen::Index n = model.size(), D = model.input_dim(), P = model.output_dim();
  std::ofstream os(path);
  if (!os) throw std::runtime_error("file " + path + ": cannot open for writing");
  os << kModelFileMagic << ' ' << kModelFileVersion << '\n';
  os << "# SE-ARD Gaussian process, Calandra eqs. (8)-(10); hyperparameters in standardised units\n";
  os << "inputs " << D << '\n' << "outputs " << P << '\n' << "samples " << n << '\n';
  write_row(os, "x_mean", m.x_mean.data(), D);
  write_row(os, "x_std", m.x_std.data(), D);
  write_row(os, "y_mean", m.y_mean.data(), P);
  write_row(os, "y_std", m.y_std.data(), P);
  for (Eigen::Index p = 0; p < P; ++p) {
    const SeArdHyper& h = m.hyper[static_cast<std::size_t>(p)];
    os << "output " << p << '\n';
    write_row(os, "log_lengthscales", h.log_lengthscales.data(), D);
    write_row(os, "log_signal_std", &h.log_signal_std, 1);
    write_row(os, "log_noise_std", &h.log_noise_std, 1);
    write_row(os, "jitter", &m.jitter[static_cast<std::size_t>(p)], 1);
    write_row(os, "alpha", m.alpha.col(p).data(), n);
  }
  os << "x\n";
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index d = 0; d < D; ++d) os << (d ? " " : "") << fmt(m.x(i, d));
    os << '\n';
  }
  os << "end\n";
  os.flush();
  if (!os) throw std::runtime_error("file " + path + ": write failed");
}

GpModel load_model(const std::string& path) {
  Reader r(path);
  {
    const auto t = r.next("header");
    if (t[0] != kModelFileMagic || t.size() != 2)
      r.fail(std::string("not a GP model file (expected '") + kModelFileMagic + " " +
             std::to_string(kModelFileVersion) + "')");
    const long version = r.to_int(t[1]);
    if (version != kModelFileVersion) {
      throw std::runtime_error("file " + path + ": version " + std::to_string(version) +
                               " not supported (expected " + std::to_string(kModelFileVersion) + ")");
    }
  }
  const Eigen::Index D = r.count("inputs", 1);
  const Eigen::Index P = r.count("outputs", 1);
  const Eigen::Index n = r.count("samples", 2);
  GpModelParts parts;
  parts.x_mean = r.vector("x_mean", D);
  parts.x_std = r.vector("x_std", D);
  parts.y_mean = r.vector("y_mean", P);
  parts.y_std = r.vector("y_std", P);
  parts.alpha.resize(n, P);
  for (Eigen::Index p = 0; p < P; ++p) {
    const auto t = r.next("output");
    if (t[0] != "output" || t.size() != 2 || r.to_int(t[1]) != p)
      r.fail("expected 'output " + std::to_string(p) + "'");
    SeArdHyper h;
    h.log_lengthscales = r.vector("log_lengthscales", D);
    h.log_signal_std = r.values("log_signal_std", 1)[0];
    h.log_noise_std = r.values("log_noise_std", 1)[0];
    parts.jitter.push_back(r.values("jitter", 1)[0]);
    parts.alpha.col(p) = r.vector("alpha", n);
    parts.hyper.push_back(std::move(h));
  }
  {
    const auto t = r.next("x");
    if (t.size() != 1 || t[0] != "x") r.fail("expected 'x', got '" + t[0] + "'");
  }
  parts.x.resize(n, D);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto t = r.next("training input row");
    if (static_cast<Eigen::Index>(t.size()) != D)
      r.fail("training input row " + std::to_string(i) + " has " + std::to_string(t.size()) +
             " values, expected " + std::to_string(D));
    for (Eigen::Index d = 0; d < D; ++d) parts.x(i, d) = r.to_double(t[static_cast<std::size_t>(d)]);
  }
  {
    const auto t = r.next("end");
    if (t.size() != 1 || t[0] != "end") r.fail("expected 'end', got '" + t[0] + "'");
  }
  try {
    return GpModel::from_parts(std::move(parts));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("file " + path + ": " + e.what());
  }
}

GpModel load_model(const std::string& path, int expected_inputs, int expected_outputs) {
  GpModel m = load_model(path);
  if (m.input_dim() != expected_inputs) {
    throw std::runtime_error("file " + path + ": model has " + std::to_string(m.input_dim()) +
                             " inputs, expected " + std::to_string(expected_inputs));
  }
  if (m.output_dim() != expected_outputs) {
    throw std::runtime_error("file " + path + ": model has " + std::to_string(m.output_dim()) +
                             " outputs, expected " + std::to_string(expected_outputs));
  }
  return m;
}

}  // namespace skinwbc::gp
