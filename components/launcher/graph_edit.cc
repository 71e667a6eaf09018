#include "components/launcher/graph_edit.h"

#include <tinyxml2.h>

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

}  // namespace skinwbc::launcher
