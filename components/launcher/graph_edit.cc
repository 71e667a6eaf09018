#include "components/launcher/graph_edit.h"

#include <tinyxml2.h>

#include <set>
#include <stdexcept>
#include <vector>

namespace skinwbc::launcher {

tinyxml2::XMLElement* find_component(tinyxml2::XMLElement* graph, const std::string& name) {
  for (auto* c = graph->FirstChildElement("component"); c != nullptr; c = c->NextSiblingElement("component")) {
    const char* n = c->Attribute("name");
    if (n != nullptr && name == n) return c;
  }
  return nullptr;
}

const char* find_param(const tinyxml2::XMLElement* component, const std::string& name) {
  for (auto* p = component->FirstChildElement("param"); p != nullptr; p = p->NextSiblingElement("param")) {
    const char* n = p->Attribute("name");
    if (n != nullptr && name == n) return p->Attribute("value");
  }
  return nullptr;
}

void set_param(tinyxml2::XMLElement* component, const std::string& name, const std::string& value) {
  for (auto* p = component->FirstChildElement("param"); p != nullptr; p = p->NextSiblingElement("param")) {
    const char* n = p->Attribute("name");
    if (n != nullptr && name == n) {
      p->SetAttribute("value", value.c_str());
      return;
    }
  }
  auto* p = component->InsertNewChildElement("param");
  p->SetAttribute("name", name.c_str());
  p->SetAttribute("value", value.c_str());
}

void anchor_relative_paths(tinyxml2::XMLElement* graph, const std::string& from_dir) {
  auto anchored = [&](const char* path) { return path[0] == '/' ? std::string(path) : from_dir + "/" + path; };
  for (auto* c = graph->FirstChildElement("component"); c != nullptr; c = c->NextSiblingElement("component")) {
    if (const char* m = find_param(c, "motion_file")) set_param(c, "motion_file", anchored(m));
    if (const char* f = c->Attribute("config")) c->SetAttribute("config", anchored(f).c_str());
  }
}

void remove_param(tinyxml2::XMLElement* component, const std::string& name) {
  for (auto* p = component->FirstChildElement("param"); p != nullptr;) {
    auto* next = p->NextSiblingElement("param");
    const char* n = p->Attribute("name");
    if (n != nullptr && name == n) component->DeleteChild(p);
    p = next;
  }
}

namespace {

tinyxml2::XMLElement* find_port(tinyxml2::XMLElement* component, const char* kind,
                                const std::string& topic) {
  for (auto* p = component->FirstChildElement(kind); p != nullptr; p = p->NextSiblingElement(kind)) {
    const char* t = p->Attribute("topic");
    if (t != nullptr && topic == t) return p;
  }
  return nullptr;
}

// Ports go before the first <param>, where the shipped graphs have them.
tinyxml2::XMLElement* insert_port(tinyxml2::XMLElement* component, const char* kind) {
  auto* port = component->GetDocument()->NewElement(kind);
  tinyxml2::XMLElement* last_port = nullptr;
  for (auto* e = component->FirstChildElement(); e != nullptr; e = e->NextSiblingElement()) {
    const std::string n = e->Name();
    if (n == "input" || n == "output") last_port = e;
  }
  if (last_port != nullptr) {
    component->InsertAfterChild(last_port, port);
  } else {
    component->InsertFirstChild(port);
  }
  return port;
}

bool remove_port(tinyxml2::XMLElement* component, const char* kind, const std::string& topic) {
  auto* p = find_port(component, kind, topic);
  if (p == nullptr) return false;
  component->DeleteChild(p);
  return true;
}

}  // namespace

void add_input(tinyxml2::XMLElement* component, const std::string& topic, const std::string& type,
               bool optional) {
  auto* p = find_port(component, "input", topic);
  if (p == nullptr) {
    p = insert_port(component, "input");
    p->SetAttribute("topic", topic.c_str());
  }
  p->SetAttribute("type", type.c_str());
  if (optional) {
    p->SetAttribute("optional", "true");
  } else {
    p->DeleteAttribute("optional");
  }
}

void add_output(tinyxml2::XMLElement* component, const std::string& topic,
                const std::string& type) {
  auto* p = find_port(component, "output", topic);
  if (p == nullptr) {
    p = insert_port(component, "output");
    p->SetAttribute("topic", topic.c_str());
  }
  p->SetAttribute("type", type.c_str());
}

bool remove_input(tinyxml2::XMLElement* component, const std::string& topic) {
  return remove_port(component, "input", topic);
}

bool remove_output(tinyxml2::XMLElement* component, const std::string& topic) {
  return remove_port(component, "output", topic);
}

bool drop_component(tinyxml2::XMLElement* graph, const std::string& name) {
  auto* c = find_component(graph, name);
  if (c == nullptr) return false;
  graph->DeleteChild(c);
  std::set<std::string> produced;
  for (auto* k = graph->FirstChildElement("component"); k != nullptr;
       k = k->NextSiblingElement("component")) {
    for (auto* o = k->FirstChildElement("output"); o != nullptr; o = o->NextSiblingElement("output")) {
      if (const char* t = o->Attribute("topic")) produced.insert(t);
    }
  }
  for (auto* k = graph->FirstChildElement("component"); k != nullptr;
       k = k->NextSiblingElement("component")) {
    for (auto* in = k->FirstChildElement("input"); in != nullptr;) {
      auto* next = in->NextSiblingElement("input");
      const char* t = in->Attribute("topic");
      if (t != nullptr && produced.count(t) == 0 && in->BoolAttribute("optional", false)) {
        k->DeleteChild(in);
      }
      in = next;
    }
  }
  return true;
}

tinyxml2::XMLElement* add_recorder(tinyxml2::XMLElement* graph, const std::string& name,
                                   const std::string& out, const std::string& topics) {
  // First in the file: a launcher going in file order starts it before the
  // writers it records (start_order puts it first too: it needs nobody).
  auto* rec = graph->GetDocument()->NewElement("component");
  graph->InsertFirstChild(rec);
  rec->SetAttribute("name", name.c_str());
  rec->SetAttribute("executable", "skinwbc_record");
  std::size_t start = 0;
  while (start < topics.size()) {
    auto end = topics.find(',', start);
    if (end == std::string::npos) end = topics.size();
    const std::string item = topics.substr(start, end - start);
    const auto colon = item.find(':');
    if (colon == std::string::npos) {
      throw std::invalid_argument("add_recorder: topic item '" + item + "' is not topic:Type");
    }
    add_input(rec, item.substr(0, colon), item.substr(colon + 1), true);
    start = end + 1;
  }
  set_param(rec, "out", out);
  set_param(rec, "topics", topics);
  return rec;
}

}  // namespace skinwbc::launcher
