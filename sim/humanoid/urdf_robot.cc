#include "sim/humanoid/urdf_robot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>
#include <zlib.h>

namespace skinwbc::sim {
namespace {

constexpr const char* kWorld = "world";

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw UrdfError(source + ": " + what);
}

// urdfdom reports why it rejects a file only through console_bridge; collect
// those messages while it parses so the exception can carry them.
class CaptureErrors : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      if (!text_.empty()) text_ += "; ";
      text_ += text;
    }
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

struct PrePass {
  std::string xml;                      // the text urdfdom parses
  std::vector<std::string> link_order;  // file order
  std::map<std::string, int> joint_file_order;
};

// Checks what urdfdom would reject with a vague message (or not at all) and
// adds the missing "world" link so urdfdom can build the tree.
PrePass pre_pass(const std::string& text, const std::string& source) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS) {
    std::ostringstream os;
    os << "malformed XML at line " << doc.ErrorLineNum() << ": " << doc.ErrorStr();
    fail(source, os.str());
  }
  tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) fail(source, "no <robot> root element");

  PrePass out;
  std::map<std::string, int> links;
  for (auto* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    const char* name = l->Attribute("name");
    if (name == nullptr) fail(source, "a <link> at line " + std::to_string(l->GetLineNum()) + " has no name");
    if (!links.emplace(name, l->GetLineNum()).second) {
      fail(source, std::string("link '") + name + "' is defined twice (line " +
                       std::to_string(l->GetLineNum()) + ")");
    }
    out.link_order.emplace_back(name);
  }
  if (links.empty()) fail(source, "the URDF defines no <link>");
  auto list = [&] {
    std::string s;
    for (const auto& n : out.link_order) s += (s.empty() ? "" : ", ") + n;
    return s;
  };

  bool need_world = false;
  int n_world = 0;
  int order = 0;
  for (auto* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const std::string line = std::to_string(j->GetLineNum());
    const char* name = j->Attribute("name");
    if (name == nullptr) fail(source, "a <joint> at line " + line + " has no name");
    const char* type = j->Attribute("type");
    out.joint_file_order[name] = order++;
    const auto* p = j->FirstChildElement("parent");
    const auto* c = j->FirstChildElement("child");
    const char* parent = p ? p->Attribute("link") : nullptr;
    const char* child = c ? c->Attribute("link") : nullptr;
    if (parent == nullptr || child == nullptr) {
      fail(source, std::string("joint '") + name + "' (line " + line + ") needs <parent link=...> and <child link=...>");
    }
    if (links.count(child) == 0) {
      fail(source, std::string("joint '") + name + "' (line " + line + ") names child link '" + child +
                       "' that is not in the URDF (links: " + list() + ")");
    }
    if (links.count(parent) == 0) {
      if (std::string(parent) != kWorld) {
        fail(source, std::string("joint '") + name + "' (line " + line + ") names parent link '" + parent +
                         "' that is not in the URDF (links: " + list() + ")");
      }
      const std::string t = type ? type : "";
      if (t != "floating" && t != "fixed") {
        fail(source, std::string("joint '") + name + "' (line " + line +
                         ") attaches to the undefined link 'world': expected type floating or fixed, got '" + t + "'");
      }
      ++n_world;
      need_world = true;
    }
  }
  if (n_world > 1) fail(source, "more than one joint attaches to the undefined link 'world'");
  if (need_world) {
    auto* w = doc.NewElement("link");
    w->SetAttribute("name", kWorld);
    robot->InsertFirstChild(w);
  }
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  out.xml = printer.CStr();
  return out;
}

Eigen::Isometry3d to_iso(const urdf::Pose& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  double w = 0, x = 0, y = 0, z = 0;
  p.rotation.getQuaternion(x, y, z, w);
  X.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return X;
}

UrdfJointType to_type(int t, const std::string& source, const std::string& name) {
  switch (t) {
    case urdf::Joint::REVOLUTE: return UrdfJointType::kRevolute;
    case urdf::Joint::CONTINUOUS: return UrdfJointType::kContinuous;
    case urdf::Joint::PRISMATIC: return UrdfJointType::kPrismatic;
    case urdf::Joint::FIXED: return UrdfJointType::kFixed;
    case urdf::Joint::FLOATING: return UrdfJointType::kFloating;
    case urdf::Joint::PLANAR: return UrdfJointType::kPlanar;
    default: fail(source, "joint '" + name + "' has an unknown type");
  }
}

bool finite(const Eigen::Matrix3d& m) { return m.allFinite(); }

}  // namespace

const char* to_string(UrdfJointType type) {
  switch (type) {
    case UrdfJointType::kRevolute: return "revolute";
    case UrdfJointType::kContinuous: return "continuous";
    case UrdfJointType::kPrismatic: return "prismatic";
    case UrdfJointType::kFixed: return "fixed";
    case UrdfJointType::kFloating: return "floating";
    case UrdfJointType::kPlanar: return "planar";
  }
  return "?";
}

int RobotDescription::find_link(const std::string& link_name) const {
  for (std::size_t i = 0; i < links.size(); ++i) {
    if (links[i].name == link_name) return static_cast<int>(i);
  }
  return -1;
}

int RobotDescription::find_joint(const std::string& joint_name) const {
  for (std::size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == joint_name) return static_cast<int>(i);
  }
  return -1;
}

std::string RobotDescription::link_list() const {
  std::string s;
  for (const auto& l : links) s += (s.empty() ? "" : ", ") + l.name;
  return s;
}

const UrdfLink& RobotDescription::require_link(const std::string& link_name,
                                               const std::string& context) const {
  const int i = find_link(link_name);
  if (i < 0) {
    fail(source, "link '" + link_name + "' named in " + context + " is not in the URDF (links: " +
                     link_list() + ")");
  }
  return links[i];
}

const UrdfJoint& RobotDescription::require_joint(const std::string& joint_name,
                                                 const std::string& context) const {
  const int i = find_joint(joint_name);
  if (i < 0) {
    std::string names;
    for (const auto& j : joints) names += (names.empty() ? "" : ", ") + j.name;
    fail(source, "joint '" + joint_name + "' named in " + context + " is not in the URDF (joints: " +
                     names + ")");
  }
  return joints[i];
}

double RobotDescription::total_mass() const {
  double m = 0;
  for (const auto& l : links) m += l.mass;
  return m;
}

RobotDescription parse_urdf(const std::string& xml, const std::string& source) {
  const PrePass pre = pre_pass(xml, source);

  CaptureErrors capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(pre.xml);
  } catch (const std::exception& e) {
    console_bridge::restorePreviousOutputHandler();
    fail(source, std::string("urdfdom rejected the file: ") + e.what());
  }
  console_bridge::restorePreviousOutputHandler();
  if (!model) {
    fail(source, "urdfdom rejected the file: " +
                     (capture.text().empty() ? std::string("(no reason given)") : capture.text()));
  }

  RobotDescription d;
  d.name = model->getName();
  d.source = source;

  // The world joint (if any) becomes the base's initial pose.
  urdf::LinkConstSharedPtr root = model->getRoot();
  if (root->name == kWorld) {
    if (root->child_joints.size() != 1) {
      fail(source, "link 'world' must have exactly one child joint, got " +
                       std::to_string(root->child_joints.size()));
    }
    const urdf::JointSharedPtr& wj = root->child_joints.front();
    if (wj->type != urdf::Joint::FLOATING && wj->type != urdf::Joint::FIXED) {
      fail(source, "joint '" + wj->name + "' to 'world' must be floating or fixed");
    }
    d.world_joint = wj->name;
    d.base_floating = wj->type == urdf::Joint::FLOATING;
    d.initial_base_pose = to_iso(wj->parent_to_joint_origin_transform);
    d.base_link = wj->child_link_name;
  } else {
    d.base_link = root->name;
  }

  for (const std::string& name : pre.link_order) {
    if (name == kWorld) continue;  // a defined but massless "world" root
    const urdf::LinkConstSharedPtr l = model->getLink(name);
    UrdfLink out;
    out.name = name;
    if (l->inertial) {
      const urdf::Inertial& in = *l->inertial;
      const Eigen::Isometry3d X = to_iso(in.origin);
      Eigen::Matrix3d I;
      I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      out.mass = in.mass;
      out.com = X.translation();
      out.inertia = X.linear() * I * X.linear().transpose();  // COM frame -> link axes
    }
    if (!(out.mass >= 0) || !std::isfinite(out.mass) || !out.com.allFinite() || !finite(out.inertia)) {
      std::ostringstream os;
      os << "link '" << name << "': mass must be finite and >= 0 with finite COM and inertia, got mass "
         << out.mass;
      fail(source, os.str());
    }
    d.links.push_back(std::move(out));
  }
  d.base = d.find_link(d.base_link);

  // Joints in tree order: depth first from the base, children in file order.
  std::function<void(const urdf::Link&, int)> visit = [&](const urdf::Link& link, int link_index) {
    std::vector<urdf::JointSharedPtr> kids = link.child_joints;
    std::sort(kids.begin(), kids.end(), [&](const auto& a, const auto& b) {
      return pre.joint_file_order.at(a->name) < pre.joint_file_order.at(b->name);
    });
    for (const auto& j : kids) {
      UrdfJoint out;
      out.name = j->name;
      out.type = to_type(j->type, source, j->name);
      out.parent = j->parent_link_name;
      out.child = j->child_link_name;
      out.parent_link = link_index;
      out.child_link = d.find_link(j->child_link_name);
      out.origin = to_iso(j->parent_to_joint_origin_transform);
      out.axis = Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z);
      if (out.type == UrdfJointType::kRevolute || out.type == UrdfJointType::kContinuous ||
          out.type == UrdfJointType::kPrismatic) {
        const double n = out.axis.norm();
        if (!(n > 1e-9) || !std::isfinite(n)) fail(source, "joint '" + j->name + "' has a zero axis");
        out.axis /= n;
      }
      if (j->limits) {
        out.has_limits = true;
        out.lower = j->limits->lower;
        out.upper = j->limits->upper;
        out.effort = j->limits->effort;
        out.velocity = j->limits->velocity;
      }
      if (j->dynamics) {
        out.damping = j->dynamics->damping;
        out.friction = j->dynamics->friction;
      }
      const int index = static_cast<int>(d.joints.size());
      d.links[out.child_link].parent_joint = index;
      d.links[link_index].child_joints.push_back(index);
      d.joints.push_back(out);
      visit(*model->getLink(j->child_link_name), d.joints.back().child_link);
    }
  };
  visit(*model->getLink(d.base_link), d.base);
  return d;
}

RobotDescription load_urdf(const std::string& path) {
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    std::fclose(f);
  } else {
    fail(path, "file not found (or not readable)");
  }
  // gzread reads gzip and, transparently, plain files.
  gzFile gz = gzopen(path.c_str(), "rb");
  if (gz == nullptr) fail(path, "cannot open the file");
  std::string text;
  char buffer[1 << 16];
  for (;;) {
    const int n = gzread(gz, buffer, sizeof buffer);
    if (n < 0) {
      int err = 0;
      const std::string msg = gzerror(gz, &err);
      gzclose(gz);
      fail(path, "read error (corrupt gzip?): " + msg);
    }
    if (n == 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
  }
  gzclose(gz);
  return parse_urdf(text, path);
}

}  // namespace skinwbc::sim
