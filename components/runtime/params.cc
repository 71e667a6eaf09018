#include "components/runtime/params.h"

#include <tinyxml2.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sched.h>
#include <set>
#include <sstream>

#include "components/runtime/types.h"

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
      const char* n = el->Attribute("name");
      const char* t = el->Attribute("topic");
      throw ConfigError(where(file, el->GetLineNum()) + "<" + el->Name() +
                        (n != nullptr ? std::string(" name='") + n + "'" : std::string()) +
                        (t != nullptr ? std::string(" topic='") + t + "'" : std::string()) +
                        ">: unknown attribute '" + a->Name() + "' (expected " +
                        (list.empty() ? std::string("none") : "one of: " + list) + ")");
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

bool is_known_type(const std::string& type) {
  for (const char* t : kMsgTypeNames) {
    if (type == t) return true;
  }
  return false;
}

std::string known_types() {
  std::string list;
  for (const char* t : kMsgTypeNames) list += (list.empty() ? "" : ", ") + std::string(t);
  return list;
}

const char* to_string(RestartPolicy p) {
  switch (p) {
    case RestartPolicy::kNever: return "never";
    case RestartPolicy::kOnFailure: return "on-failure";
    case RestartPolicy::kAlways: return "always";
  }
  return "never";
}

namespace {

// "<component name='balance'>" or "<graph>": how an element is named in errors.
std::string element_label(const tinyxml2::XMLElement* el) {
  std::string s = std::string("<") + el->Name();
  if (const char* n = el->Attribute("name")) s += std::string(" name='") + n + "'";
  if (const char* t = el->Attribute("topic")) s += std::string(" topic='") + t + "'";
  return s + ">";
}

[[noreturn]] void bad_attribute(const tinyxml2::XMLElement* el, const std::string& file,
                                const char* attr, const std::string& expected) {
  throw ConfigError(where(file, el->GetLineNum()) + element_label(el) + ": attribute '" + attr +
                    "': expected " + expected + ", got '" + el->Attribute(attr) + "'");
}

long int_attribute(const tinyxml2::XMLElement* el, const std::string& file, const char* attr,
                   long def, long lo, long hi) {
  const char* v = el->Attribute(attr);
  if (v == nullptr) return def;
  errno = 0;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (*v == '\0' || errno != 0 || *end != '\0' || x < lo || x > hi) {
    bad_attribute(el, file, attr,
                  "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return x;
}

bool bool_attribute(const tinyxml2::XMLElement* el, const std::string& file, const char* attr,
                    bool def) {
  const char* v = el->Attribute(attr);
  if (v == nullptr) return def;
  const std::string s = v;
  if (s == "true" || s == "1") return true;
  if (s == "false" || s == "0") return false;
  bad_attribute(el, file, attr, "true or false");
}

std::string folder_of(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

std::string read_file(const std::string& path, bool& ok) {
  std::ifstream in(path);
  ok = static_cast<bool>(in);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

ParamEntry parse_param(const tinyxml2::XMLElement* p, const std::string& file,
                       const std::string& owner) {
  check_attributes(p, file, {"name", "value"});
  ParamEntry e;
  e.line = p->GetLineNum();
  e.name = required_attribute(p, file, "name");
  const char* v = p->Attribute("value");
  if (v == nullptr) {
    throw ConfigError(where(file, e.line) + owner + ", parameter '" + e.name +
                      "': missing attribute 'value'");
  }
  e.value = v;
  return e;
}

PortSpec parse_port(const tinyxml2::XMLElement* el, const std::string& file, bool input) {
  if (input) {
    check_attributes(el, file, {"topic", "type", "optional"});
  } else {
    check_attributes(el, file, {"topic", "type", "shared"});
  }
  PortSpec port;
  port.line = el->GetLineNum();
  port.topic = required_attribute(el, file, "topic");
  port.type = required_attribute(el, file, "type");
  if (!is_known_type(port.type)) {
    throw ConfigError(where(file, port.line) + element_label(el) + ": unknown type '" +
                      port.type + "' (expected one of: " + known_types() + ")");
  }
  if (input) port.optional = bool_attribute(el, file, "optional", false);
  if (!input) port.shared = bool_attribute(el, file, "shared", false);
  return port;
}

// The params of a component's config file, appended to its own: a name in
// both places is an error naming both, since which one wins would be a guess.
void load_config_file(ComponentSpec& c, const tinyxml2::XMLElement* el, const std::string& origin) {
  const std::string& path = c.config;
  bool ok = false;
  const std::string xml = read_file(path, ok);
  if (!ok) {
    throw ConfigError(where(origin, el->GetLineNum()) + element_label(el) +
                      ": attribute 'config': cannot open config file '" + path + "'");
  }
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    throw ConfigError(where(path, doc.ErrorLineNum()) + "malformed XML: " + doc.ErrorStr() +
                      " (config file of component '" + c.name + "', " + origin + ":" +
                      std::to_string(c.line) + ")");
  }
  const auto* root = doc.RootElement();
  if (root == nullptr || std::string(root->Name()) != "config") {
    throw ConfigError(where(path, root ? root->GetLineNum() : 1) +
                      "expected root element <config>, got <" +
                      (root ? root->Name() : "nothing") + ">");
  }
  check_attributes(root, path, {});
  const std::string owner = "component '" + c.name + "'";
  const std::size_t own = c.params.size();
  for (auto* p = root->FirstChildElement(); p != nullptr; p = p->NextSiblingElement()) {
    if (std::string(p->Name()) != "param") {
      throw ConfigError(where(path, p->GetLineNum()) + "<config>: unknown element <" +
                        p->Name() + "> (expected <param>)");
    }
    ParamEntry e = parse_param(p, path, owner);
    e.file = path;
    for (std::size_t i = 0; i < c.params.size(); ++i) {
      const auto& prev = c.params[i];
      if (prev.name != e.name) continue;
      if (i < own) {
        throw ConfigError(where(path, e.line) + owner + ": parameter '" + e.name +
                          "' is given both here and in the graph at " + origin + ":" +
                          std::to_string(prev.line) + " (give it in one place)");
      }
      throw ConfigError(where(path, e.line) + owner + ": parameter '" + e.name +
                        "' is given twice in the config file (first at line " +
                        std::to_string(prev.line) + ")");
    }
    c.params.push_back(std::move(e));
  }
}

ComponentSpec parse_component(const tinyxml2::XMLElement* el, const std::string& origin) {
  check_attributes(el, origin,
                   {"name", "executable", "rate", "slot", "host", "strength", "restart",
                    "max_restarts", "config"});
  ComponentSpec c;
  c.line = el->GetLineNum();
  c.name = required_attribute(el, origin, "name");
  c.executable = required_attribute(el, origin, "executable");
  if (const char* r = el->Attribute("rate")) {
    if (!parse_double(r, c.rate_hz) || c.rate_hz <= 0.0 || c.rate_hz > 1e6) {
      bad_attribute(el, origin, "rate", "a rate in Hz in (0, 1e6]");
    }
  }
  if (el->Attribute("slot") != nullptr) c.slot = required_attribute(el, origin, "slot");
  if (el->Attribute("host") != nullptr) c.host = required_attribute(el, origin, "host");
  c.strength = static_cast<int>(int_attribute(el, origin, "strength", 0, 0, 1'000'000));
  if (const char* r = el->Attribute("restart")) {
    const std::string s = r;
    if (s == "never") {
      c.restart = RestartPolicy::kNever;
    } else if (s == "on-failure") {
      c.restart = RestartPolicy::kOnFailure;
    } else if (s == "always") {
      c.restart = RestartPolicy::kAlways;
    } else {
      bad_attribute(el, origin, "restart", "a restart policy: never | on-failure | always");
    }
  }
  c.max_restarts = static_cast<int>(int_attribute(el, origin, "max_restarts", 3, 0, 1'000'000));
  if (c.strength > 0 && c.slot.empty()) {
    throw ConfigError(where(origin, c.line) + element_label(el) +
                      ": attribute 'strength' needs a slot (ownership strength orders the "
                      "alternatives of one slot), got strength='" +
                      el->Attribute("strength") + "' and no slot");
  }
  const std::string owner = "component '" + c.name + "'";
  for (auto* p = el->FirstChildElement(); p != nullptr; p = p->NextSiblingElement()) {
    const std::string kind = p->Name();
    if (kind == "param") {
      ParamEntry e = parse_param(p, origin, owner);
      for (const auto& prev : c.params) {
        if (prev.name == e.name) {
          throw ConfigError(where(origin, e.line) + owner + ": parameter '" + e.name +
                            "' is given twice (first at line " + std::to_string(prev.line) +
                            ")");
        }
      }
      c.params.push_back(std::move(e));
    } else if (kind == "input" || kind == "output") {
      const bool input = kind == "input";
      PortSpec port = parse_port(p, origin, input);
      for (const auto* list : {&c.inputs, &c.outputs}) {
        for (const auto& prev : *list) {
          if (prev.topic != port.topic) continue;
          const bool same = (list == &c.inputs) == input;
          throw ConfigError(where(origin, port.line) + owner + ": <" + kind + " topic='" +
                            port.topic + "'> duplicates the " +
                            (list == &c.inputs ? "<input>" : "<output>") + " at line " +
                            std::to_string(prev.line) +
                            (same ? " (one port per topic)"
                                  : " (a component cannot read the topic it writes)"));
        }
      }
      (input ? c.inputs : c.outputs).push_back(std::move(port));
    } else {
      throw ConfigError(where(origin, p->GetLineNum()) + owner + ": unknown element <" + kind +
                        "> (expected <input>, <output> or <param>)");
    }
  }
  if (const char* cfg = el->Attribute("config")) {
    const std::string f = cfg;
    if (f.empty()) bad_attribute(el, origin, "config", "a config file path");
    c.config = f.front() == '/' ? f : folder_of(origin) + "/" + f;
    load_config_file(c, el, origin);
  }
  return c;
}

}  // namespace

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
  for (auto* el = root->FirstChildElement(); el != nullptr; el = el->NextSiblingElement()) {
    const std::string kind = el->Name();
    if (kind == "host") {
      check_attributes(el, origin, {"name", "address"});
      HostSpec h;
      h.line = el->GetLineNum();
      h.name = required_attribute(el, origin, "name");
      h.address = required_attribute(el, origin, "address");
      for (const auto& prev : g.hosts) {
        if (prev.name == h.name) {
          throw ConfigError(where(origin, h.line) + "<host name='" + h.name +
                            "'>: duplicate host (first declared at line " +
                            std::to_string(prev.line) + ")");
        }
      }
      g.hosts.push_back(std::move(h));
    } else if (kind == "component") {
      ComponentSpec c = parse_component(el, origin);
      for (const auto& prev : g.components) {
        if (prev.name == c.name) {
          throw ConfigError(where(origin, c.line) + "component name '" + c.name +
                            "' is used twice (first at line " + std::to_string(prev.line) +
                            ")");
        }
      }
      g.components.push_back(std::move(c));
    } else {
      throw ConfigError(where(origin, el->GetLineNum()) + "<graph>: unknown element <" + kind +
                        "> (expected <component> or <host>)");
    }
  }
  if (g.components.empty()) {
    throw ConfigError(where(origin, root->GetLineNum()) + "graph '" + g.name +
                      "' has no <component>");
  }
  // Hosts are checked once all are known: a <host> may follow its components.
  if (!g.hosts.empty()) {
    std::string list;
    for (const auto& h : g.hosts) list += (list.empty() ? "" : ", ") + h.name;
    for (const auto& c : g.components) {
      if (c.host.empty()) continue;
      const bool declared = std::any_of(g.hosts.begin(), g.hosts.end(),
                                        [&](const HostSpec& h) { return h.name == c.host; });
      if (!declared) {
        throw ConfigError(where(origin, c.line) + "<component name='" + c.name +
                          "'>: attribute 'host': expected a declared host (" + list +
                          "), got '" + c.host + "'");
      }
    }
  }
  return g;
}

GraphSpec load_graph(const std::string& path) {
  bool ok = false;
  const std::string xml = read_file(path, ok);
  if (!ok) throw ConfigError(path + ": cannot open graph file");
  return parse_graph(xml, path);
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
  throw ConfigError(where(e.file.empty() ? file_ : e.file, e.line) + "component '" + spec_.name +
                    "', parameter '" + e.name + "': expected " + expected + ", got '" + e.value +
                    "'");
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
      throw ConfigError(where(e.file.empty() ? file_ : e.file, e.line) + "component '" +
                        spec_.name + "': unknown parameter '" + e.name + "' (known: " + list + ")");
    }
  }
}

std::optional<std::vector<int>> parse_cpu_list(const std::string& text) {
  std::vector<int> out;
  std::size_t start = 0;
  for (;;) {
    const auto end = text.find(',', start);
    const std::string tok = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    char* endp = nullptr;
    const long cpu = std::strtol(tok.c_str(), &endp, 10);
    if (tok.empty() || *endp != '\0' || cpu < 0 || cpu >= CPU_SETSIZE) return std::nullopt;
    out.push_back(static_cast<int>(cpu));
    if (end == std::string::npos) return out;
    start = end + 1;
  }
}

}  // namespace skinwbc::runtime
