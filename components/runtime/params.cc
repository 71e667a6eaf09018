#include "components/runtime/params.h"

#include <tinyxml2.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

namespace skinwbc::runtime {
namespace {

std::string where(const std::string& file, int line) {
  return file + ":" + std::to_string(line) + ": ";
}

// Attributes an element may carry; anything else is a typo worth reporting.
void check_attributes(const tinyxml2::XMLElement* el, const std::string& file,
                      const std::set<std::string>& allowed) {
  for (auto* a = el->FirstAttribute(); a != nullptr; a = a->Next()) {
    if (allowed.count(a->Name()) == 0) {
      std::string list;
      for (const auto& s : allowed) list += (list.empty() ? "" : ", ") + s;
      throw ConfigError(where(file, el->GetLineNum()) + "<" + el->Name() +
                        ">: unknown attribute '" + a->Name() + "' (expected one of: " + list +
                        ")");
    }
  }
}

std::string required_attribute(const tinyxml2::XMLElement* el, const std::string& file,
                               const char* attr) {
  const char* v = el->Attribute(attr);
  if (v == nullptr || *v == '\0') {
    throw ConfigError(where(file, el->GetLineNum()) + "<" + el->Name() +
                      ">: missing attribute '" + attr + "'");
  }
  return v;
}

bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return errno == 0 && end != nullptr && *end == '\0' && std::isfinite(out);
}

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

const ComponentSpec& GraphSpec::component(const std::string& wanted) const {
  for (const auto& c : components) {
    if (c.name == wanted) return c;
  }
  std::string list;
  for (const auto& c : components) list += (list.empty() ? "" : ", ") + c.name;
  throw ConfigError(file + ": no component named '" + wanted + "' in graph '" + name +
                    "' (components: " + list + ")");
}

GraphSpec parse_graph(const std::string& xml, const std::string& origin) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    throw ConfigError(where(origin, doc.ErrorLineNum()) + "malformed XML: " +
                      doc.ErrorStr());
  }
  const auto* root = doc.RootElement();
  if (root == nullptr || std::string(root->Name()) != "graph") {
    throw ConfigError(where(origin, root ? root->GetLineNum() : 1) +
                      "expected root element <graph>, got <" +
                      (root ? root->Name() : "nothing") + ">");
  }
  check_attributes(root, origin, {"name", "domain"});
  GraphSpec g;
  g.file = origin;
  g.name = required_attribute(root, origin, "name");
  if (root->Attribute("domain") != nullptr) {
    int d = -1;
    if (root->QueryIntAttribute("domain", &d) != tinyxml2::XML_SUCCESS || d < 0 || d > 232) {
      throw ConfigError(where(origin, root->GetLineNum()) +
                        "<graph>: attribute 'domain': expected an integer in [0, 232], got '" +
                        root->Attribute("domain") + "'");
    }
    g.domain = d;
  }
  std::set<std::string> names;
  for (auto* el = root->FirstChildElement(); el != nullptr; el = el->NextSiblingElement()) {
    if (std::string(el->Name()) != "component") {
      throw ConfigError(where(origin, el->GetLineNum()) + "<graph>: unexpected element <" +
                        el->Name() + "> (expected <component>)");
    }
    check_attributes(el, origin, {"name", "executable"});
    ComponentSpec c;
    c.line = el->GetLineNum();
    c.name = required_attribute(el, origin, "name");
    c.executable = required_attribute(el, origin, "executable");
    if (!names.insert(c.name).second) {
      throw ConfigError(where(origin, c.line) + "component name '" + c.name +
                        "' is used twice");
    }
    std::set<std::string> pnames;
    for (auto* p = el->FirstChildElement(); p != nullptr; p = p->NextSiblingElement()) {
      if (std::string(p->Name()) != "param") {
        throw ConfigError(where(origin, p->GetLineNum()) + "component '" + c.name +
                          "': unexpected element <" + p->Name() + "> (expected <param>)");
      }
      check_attributes(p, origin, {"name", "value"});
      ParamEntry e;
      e.line = p->GetLineNum();
      e.name = required_attribute(p, origin, "name");
      const char* v = p->Attribute("value");
      if (v == nullptr) {
        throw ConfigError(where(origin, e.line) + "component '" + c.name + "', parameter '" +
                          e.name + "': missing attribute 'value'");
      }
      e.value = v;
      if (!pnames.insert(e.name).second) {
        throw ConfigError(where(origin, e.line) + "component '" + c.name + "': parameter '" +
                          e.name + "' is given twice");
      }
      c.params.push_back(std::move(e));
    }
    g.components.push_back(std::move(c));
  }
  if (g.components.empty()) {
    throw ConfigError(where(origin, root->GetLineNum()) + "graph '" + g.name +
                      "' has no <component>");
  }
  return g;
}

GraphSpec load_graph(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open graph file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_graph(ss.str(), path);
}

ParamSet::ParamSet(std::string file, ComponentSpec spec)
    : file_(std::move(file)), spec_(std::move(spec)) {}

ParamEntry* ParamSet::find(const std::string& name) {
  known_.push_back(name);
  for (auto& e : spec_.params) {
    if (e.name == name) {
      e.used = true;
      return &e;
    }
  }
  return nullptr;
}

void ParamSet::fail(const ParamEntry& e, const std::string& expected) const {
  throw ConfigError(where(file_, e.line) + "component '" + spec_.name + "', parameter '" +
                    e.name + "': expected " + expected + ", got '" + e.value + "'");
}

double ParamSet::get_double(const std::string& name, double def, double lo, double hi) {
  const std::string range = "a number in [" + fmt(lo) + ", " + fmt(hi) + "]";
  const ParamEntry* e = find(name);
  if (e == nullptr) return def;
  double v = 0;
  if (!parse_double(e->value, v) || v < lo || v > hi) fail(*e, range);
  return v;
}

long ParamSet::get_int(const std::string& name, long def, long lo, long hi) {
  const std::string range =
      "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  const ParamEntry* e = find(name);
  if (e == nullptr) return def;
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(e->value.c_str(), &end, 10);
  if (e->value.empty() || errno != 0 || *end != '\0' || v < lo || v > hi) fail(*e, range);
  return v;
}

bool ParamSet::get_bool(const std::string& name, bool def) {
  const ParamEntry* e = find(name);
  if (e == nullptr) return def;
  if (e->value == "true" || e->value == "1") return true;
  if (e->value == "false" || e->value == "0") return false;
  fail(*e, "true or false");
}

std::string ParamSet::get_string(const std::string& name, const std::string& def) {
  const ParamEntry* e = find(name);
  if (e == nullptr) return def;
  if (e->value.empty()) fail(*e, "a non-empty string");
  return e->value;
}

std::string ParamSet::get_choice(const std::string& name, const std::string& def,
                                 const std::vector<std::string>& choices) {
  const ParamEntry* e = find(name);
  if (e == nullptr) return def;
  if (std::find(choices.begin(), choices.end(), e->value) == choices.end()) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : " | ") + c;
    fail(*e, "one of " + list);
  }
  return e->value;
}

std::vector<double> ParamSet::get_vector(const std::string& name,
                                         const std::vector<double>& def, std::size_t n,
                                         double lo, double hi) {
  const std::string expected = std::to_string(n) + " numbers in [" + fmt(lo) + ", " +
                               fmt(hi) + "] separated by spaces or commas";
  const ParamEntry* e = find(name);
  if (e == nullptr) {
    if (def.size() != n) {
      throw std::logic_error("default of parameter '" + name + "' has the wrong length");
    }
    return def;
  }
  std::string s = e->value;
  std::replace(s.begin(), s.end(), ',', ' ');
  std::istringstream in(s);
  std::vector<double> out;
  std::string tok;
  while (in >> tok) {
    double v = 0;
    if (!parse_double(tok, v) || v < lo || v > hi) fail(*e, expected);
    out.push_back(v);
  }
  if (out.size() != n) fail(*e, expected);
  return out;
}

std::vector<double> ParamSet::require_vector(const std::string& name, std::size_t n,
                                             double lo, double hi) {
  bool given = false;
  for (const auto& e : spec_.params) given = given || e.name == name;
  if (!given) {
    throw ConfigError(where(file_, spec_.line) + "component '" + spec_.name +
                      "': missing required parameter '" + name + "' (" + std::to_string(n) +
                      " numbers)");
  }
  return get_vector(name, std::vector<double>(n, 0.0), n, lo, hi);
}

void ParamSet::reject(const std::string& name, const std::string& expected) const {
  for (const auto& e : spec_.params) {
    if (e.name == name) fail(e, expected);
  }
  throw ConfigError(where(file_, spec_.line) + "component '" + spec_.name + "', parameter '" +
                    name + "': expected " + expected);
}

void ParamSet::reject_component(const std::string& what) const {
  throw ConfigError(where(file_, spec_.line) + "component '" + spec_.name + "': " + what);
}

void ParamSet::finish() const {
  for (const auto& e : spec_.params) {
    if (!e.used) {
      std::string list;
      for (const auto& k : known_) list += (list.empty() ? "" : ", ") + k;
      throw ConfigError(where(file_, e.line) + "component '" + spec_.name +
                        "': unknown parameter '" + e.name + "' (known: " + list + ")");
    }
  }
}

}  // namespace skinwbc::runtime
