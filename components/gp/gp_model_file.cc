#include "components/gp/gp_model_file.h"

#include <limits>

#include "components/common/text_model_reader.h"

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

std::string fmt(double v) { return common::format_exact(v); }

void write_row(std::ostream& os, const char* key, const double* v, Eigen::Index count,
               Eigen::Index stride = 1) {
  os << key;
  for (Eigen::Index i = 0; i < count; ++i) os << ' ' << fmt(v[i * stride]);
  os << '\n';
}

using Reader = common::TextModelReader;

Eigen::VectorXd vector(Reader& r, const char* key, Eigen::Index count) {
  const auto v = r.doubles(key, static_cast<std::size_t>(count));
  return Eigen::Map<const Eigen::VectorXd>(v.data(), count);
}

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
  const Eigen::Index D = r.count("inputs", 1, std::numeric_limits<int>::max());
  const Eigen::Index P = r.count("outputs", 1, std::numeric_limits<int>::max());
  const Eigen::Index n = r.count("samples", 2, std::numeric_limits<int>::max());
  GpModelParts parts;
  parts.x_mean = vector(r, "x_mean", D);
  parts.x_std = vector(r, "x_std", D);
  parts.y_mean = vector(r, "y_mean", P);
  parts.y_std = vector(r, "y_std", P);
  parts.alpha.resize(n, P);
  for (Eigen::Index p = 0; p < P; ++p) {
    const auto t = r.next("output");
    if (t[0] != "output" || t.size() != 2 || r.to_int(t[1]) != p)
      r.fail("expected 'output " + std::to_string(p) + "'");
    SeArdHyper h;
    h.log_lengthscales = vector(r, "log_lengthscales", D);
    h.log_signal_std = r.doubles("log_signal_std", 1)[0];
    h.log_noise_std = r.doubles("log_noise_std", 1)[0];
    parts.jitter.push_back(r.doubles("jitter", 1)[0]);
    parts.alpha.col(p) = vector(r, "alpha", n);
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
