#pragma once
/// @file
/// Editing a graph file's XML (tinyxml2) before it is run: what the
/// experiments and the integration tests do to the shipped graphs (a run's
/// duration, pushes, a recorder added). Validation stays with the
/// components, which read the edited file like any other.
#include <string>

namespace tinyxml2 {
class XMLElement;
}

namespace skinwbc::launcher {

/// The <component name="NAME"> child of `graph`, or nullptr.
tinyxml2::XMLElement* find_component(tinyxml2::XMLElement* graph, const std::string& name);
/// The value of the component's <param name="NAME">, or nullptr.
const char* find_param(const tinyxml2::XMLElement* component, const std::string& name);
/// Sets the component's <param name="NAME">, adding it if absent.
void set_param(tinyxml2::XMLElement* component, const std::string& name, const std::string& value);

}  // namespace skinwbc::launcher
