#include "components/common/text_model_reader.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace skinwbc::common {

TextModelReader::TextModelReader(const std::string& path) : path_(path), in_(path) {
  if (!in_) throw std::runtime_error("file " + path_ + ": cannot open for reading");
}

void TextModelReader::fail(const std::string& what) const {
  throw std::runtime_error("file " + path_ + ", line " + std::to_string(line_no_) + ": " + what);
}

std::vector<std::string> TextModelReader::next(const std::string& expecting) {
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
  fail("unexpected end of file (truncated?), expected " + expecting);
}

double TextModelReader::to_double(const std::string& s) const {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    fail("'" + s + "' is not a finite number");
  }
  return v;
}

long TextModelReader::to_int(const std::string& s) const {
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE) fail("'" + s + "' is not an integer");
  return v;
}

std::vector<std::string> TextModelReader::keyed(const std::string& key, std::size_t count) {
  auto t = next("'" + key + "'");
  if (t[0] != key) fail("expected '" + key + "', got '" + t[0] + "'");
  if (t.size() - 1 != count) {
    fail("'" + key + "' has " + std::to_string(t.size() - 1) + " values, expected " +
         std::to_string(count));
  }
  t.erase(t.begin());
  return t;
}

std::vector<double> TextModelReader::doubles(const std::string& key, std::size_t count) {
  std::vector<double> v;
  v.reserve(count);
  for (const auto& s : keyed(key, count)) v.push_back(to_double(s));
  return v;
}

long TextModelReader::count(const std::string& key, long min, long max) {
  const long v = to_int(keyed(key, 1)[0]);
  if (v < min || v > max) {
    fail("'" + key + "' is " + std::to_string(v) + ", expected " + std::to_string(min) + ".." +
         std::to_string(max));
  }
  return v;
}

std::string format_exact(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace skinwbc::common
