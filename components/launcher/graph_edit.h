#pragma once
/// @file
/// Editing a graph file's XML (tinyxml2) before it is run: what the
/// experiments and the integration tests do to the shipped graphs (a run's
/// duration, pushes, a recorder added, components dropped). Validation
/// stays with the reader of the edited file (runtime::parse_graph,
/// launcher::check_graph, the components), which reads it like any other;
/// the helpers keep the explicit wiring (<input>/<output>) in step with
/// the edits so that the edited graph still checks.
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
/// Removes the component's <param name="NAME"> if it has one.
void remove_param(tinyxml2::XMLElement* component, const std::string& name);

/// Adds <input topic="TOPIC" type="TYPE" [optional="true"]/> unless the
/// component already has an input of that topic (then only the flags are set).
void add_input(tinyxml2::XMLElement* component, const std::string& topic, const std::string& type,
               bool optional = false);
/// Adds <output topic="TOPIC" type="TYPE"/> unless it is there already.
void add_output(tinyxml2::XMLElement* component, const std::string& topic,
                const std::string& type);
/// Removes the component's <input topic="TOPIC"> (what it no longer reads in
/// the mode a run gives it); false if it had none.
bool remove_input(tinyxml2::XMLElement* component, const std::string& topic);
/// Removes the component's <output topic="TOPIC">; false if it had none.
bool remove_output(tinyxml2::XMLElement* component, const std::string& topic);

/// For a copy of a graph written to another folder: makes every relative
/// file named relative to the graph's folder (the trajectory's
/// `motion_file`, a component's `config=`) absolute against `from_dir`,
/// the original's folder. Absolute ones stay.
void anchor_relative_paths(tinyxml2::XMLElement* graph, const std::string& from_dir);

/// Removes component NAME from the graph, and from every other component
/// the optional inputs that nobody produces any more (a required input left
/// unproduced stays: check_graph then reports it, since its consumer needs
/// a different mode). Returns whether the component was there.
bool drop_component(tinyxml2::XMLElement* graph, const std::string& name);

/// Adds (as the first component) a skinwbc_record component NAME recording `topics` ("topic:Type"
/// items, comma separated) into `out`, each declared as an optional input
/// (a recorder needs no producer). Returns the new element.
tinyxml2::XMLElement* add_recorder(tinyxml2::XMLElement* graph, const std::string& name,
                                   const std::string& out, const std::string& topics);

}  // namespace skinwbc::launcher
