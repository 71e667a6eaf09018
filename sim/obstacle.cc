#include "sim/obstacle.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Simbody.h>

namespace skinwbc::sim {
namespace {

// Placement. The reference the arm tracks is q(t) = q0 + A sin(2π f t),
// q0 = (−30°, 30°, 0°, 45°), A = (0.35, 0.35, 0.45, 0.45) rad,
// f = (0.4, 0.3, 0.5, 0.4) Hz (period 10 s). Forward kinematics of the
// forearm axis over that period (ArmModel bodies, findStationLocationInGround
// of frame-3 stations z = 0, 0.1, 0.19 m every 0.25 s; see the test
// Placement.ForearmSweepsIntoEachObstacle, which recomputes it) gives:
//  * the forearm lies roughly horizontal in front of the robot, elbow at
//    x ≈ −0.06…−0.13, hand at x ≈ −0.23…−0.31; it swings sideways with the
//    hand between y ≈ −0.07 and y ≈ −0.35 (shoulder roll and yaw), and the
//    whole capsule stays between z ≈ −0.045 and z ≈ 0.15;
//  * its outward (−y) extremes come at t ≈ 1.25, 3.75 and 7.5 s (hand at
//    y ≈ −0.32…−0.35, mid-forearm at y ≈ −0.26…−0.29).
// So the table top goes at z = −0.06 (just under the lowest capsule point)
// and each obstacle stands outboard of the arm with its inner face at
// y = kObstacleInnerY, centred at x = kObstacleX under the middle of the
// forearm, where the skin is (a first placement at x = −0.22, y = −0.30 met
// the unskinned wrist/hand): the free (contact-less) trajectory then runs the
// capsule
// into it on each outward swing, and leaves it clear at q0 and on the
// inward half of the cycle. The arm therefore pushes the obstacle outwards
// (−y), as the bottle is pushed in Calandra et al., Sec. IV-C.
constexpr double kObstacleX = -0.17;
constexpr double kObstacleInnerY = -0.27;

std::string field(const ObstacleParams& p, const char* name) {
  return "ObstacleParams '" + p.name + "': " + name;
}

[[noreturn]] void bad(const std::string& what, const char* expected, double got) {
  std::ostringstream os;
  os << what << " must be " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

SimTK::Vec3 to_vec3(const Vec3& v) { return SimTK::Vec3(v[0], v[1], v[2]); }
Vec3 from_vec3(const SimTK::Vec3& v) { return Vec3{v[0], v[1], v[2]}; }

double half_height(const ObstacleParams& p) {
  return p.shape == ObstacleShape::kCylinder ? p.height / 2 : p.half_sizes[2];
}

// Signed distance from point x (obstacle frame) to the obstacle's solid, and
// the outward unit normal of the nearest surface point. Convex solids: the
// signed distance is a convex function of x.
double signed_distance(const ObstacleParams& p, const SimTK::Vec3& x, SimTK::Vec3* normal) {
  if (p.shape == ObstacleShape::kBox) {
    const auto& h = p.half_sizes;
    SimTK::Vec3 q(std::abs(x[0]) - h[0], std::abs(x[1]) - h[1], std::abs(x[2]) - h[2]);
    const double qmax = std::max({q[0], q[1], q[2]});
    if (qmax <= 0) {  // inside: nearest face
      const int k = q[0] == qmax ? 0 : (q[1] == qmax ? 1 : 2);
      if (normal) {
        *normal = SimTK::Vec3(0);
        (*normal)[k] = x[k] >= 0 ? 1.0 : -1.0;
      }
      return qmax;
    }
    SimTK::Vec3 d(0);
    for (int k = 0; k < 3; ++k) {
      if (q[k] > 0) d[k] = x[k] >= 0 ? q[k] : -q[k];
    }
    const double dist = d.norm();
    if (normal) *normal = d / dist;
    return dist;
  }
  const double rho = std::sqrt(x[0] * x[0] + x[1] * x[1]);
  const SimTK::Vec3 radial = rho > 1e-12 ? SimTK::Vec3(x[0] / rho, x[1] / rho, 0)
                                         : SimTK::Vec3(1, 0, 0);
  const SimTK::Vec3 axial(0, 0, x[2] >= 0 ? 1.0 : -1.0);
  const double dr = rho - p.radius;
  const double dz = std::abs(x[2]) - p.height / 2;
  if (dr <= 0 && dz <= 0) {
    if (normal) *normal = dr > dz ? radial : axial;
    return std::max(dr, dz);
  }
  const double er = std::max(dr, 0.0);
  const double ez = std::max(dz, 0.0);
  const double dist = std::sqrt(er * er + ez * ez);
  if (normal) *normal = (er * radial + ez * axial) / dist;
  return dist;
}

// Regularized Coulomb friction force for sliding velocity v_t (Simbody
// HuntCrossleyForce's friction law, without its viscous term).
SimTK::Vec3 friction_force(const ObstacleParams& p, double f_n, const SimTK::Vec3& v_t) {
  const double v = v_t.norm();
  if (v < 1e-12 || f_n <= 0) return SimTK::Vec3(0);
  const double r = v / p.transition_velocity;
  const double mu = std::min(r, 1.0) * (p.dynamic_friction +
                                        2 * (p.static_friction - p.dynamic_friction) / (1 + r * r));
  return -f_n * mu / v * v_t;
}

double hunt_crossley(double k, double c, double delta, double delta_dot) {
  return std::max(0.0, k * delta * (1 + c * delta_dot));
}

// Support points for the table contact, obstacle frame (fixed count, no
// allocation): 8 box corners, or 8 points on each cylinder rim.
constexpr int kSupportPoints = 16;
int support_points(const ObstacleParams& p, std::array<SimTK::Vec3, kSupportPoints>& pts) {
  if (p.shape == ObstacleShape::kBox) {
    const auto& h = p.half_sizes;
    int n = 0;
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sy = -1; sy <= 1; sy += 2)
        for (int sz = -1; sz <= 1; sz += 2) pts[n++] = SimTK::Vec3(sx * h[0], sy * h[1], sz * h[2]);
    return n;
  }
  for (int k = 0; k < 8; ++k) {
    const double a = 2 * SimTK::Pi * k / 8;
    const double x = p.radius * std::cos(a), y = p.radius * std::sin(a);
    pts[k] = SimTK::Vec3(x, y, -p.height / 2);
    pts[k + 8] = SimTK::Vec3(x, y, p.height / 2);
  }
  return kSupportPoints;
}

// World-frame result of the forearm–obstacle contact.
struct ArmContact {
  bool in_contact = false;
  SimTK::Vec3 point_G{0};     // on the capsule surface
  SimTK::Vec3 normal_G{0};    // obstacle -> forearm
  SimTK::Vec3 force_G{0};     // on the forearm
  double normal_force = 0;
  double penetration = 0;
};

// Needs s realized to Stage::Velocity.
// The capsule's segment in the limb frame and its half length (a bounding
// sphere test), precomputed once per force element.
struct Segment {
  SimTK::Vec3 a{0}, b{0};
  double half_length = 0;
  double radius = 0;
};

Segment segment(const Capsule& c) {
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(c.a[k]) || !std::isfinite(c.b[k])) {
      bad("Capsule a/b[" + std::to_string(k) + "]", "finite (m)", std::isfinite(c.a[k]) ? c.b[k] : c.a[k]);
    }
  }
  if (!(c.radius > 0) || !std::isfinite(c.radius)) bad("Capsule radius", "finite and > 0 m", c.radius);
  Segment g;
  g.a = to_vec3(c.a);
  g.b = to_vec3(c.b);
  g.half_length = (g.b - g.a).norm() / 2;
  g.radius = c.radius;
  return g;
}

ArmContact arm_contact(const SimTK::State& s, const SimTK::MobilizedBody& forearm,
                       const SimTK::MobilizedBody& obstacle, const ObstacleParams& p,
                       const Segment& o) {
  ArmContact c;
  const SimTK::Transform& X_GF = forearm.getBodyTransform(s);
  const SimTK::Transform& X_GO = obstacle.getBodyTransform(s);
  const SimTK::Transform X_OF = ~X_GO * X_GF;
  const SimTK::Vec3 a = X_OF * o.a;
  const SimTK::Vec3 b = X_OF * o.b;
  // Cheap rejection: bounding spheres.
  const double reach = p.shape == ObstacleShape::kCylinder
                           ? std::sqrt(p.radius * p.radius + p.height * p.height / 4)
                           : SimTK::Vec3(p.half_sizes[0], p.half_sizes[1], p.half_sizes[2]).norm();
  const SimTK::Vec3 mid = (a + b) / 2;
  if (mid.norm() > reach + o.half_length + o.radius) return c;
  // The signed distance from the segment a + t (b − a) is convex in t:
  // golden-section search, fixed iteration count (deterministic, 1e-9 in t).
  const double g = (std::sqrt(5.0) - 1) / 2;
  double lo = 0, hi = 1;
  double t1 = hi - g * (hi - lo), t2 = lo + g * (hi - lo);
  double f1 = signed_distance(p, a + t1 * (b - a), nullptr);
  double f2 = signed_distance(p, a + t2 * (b - a), nullptr);
  for (int it = 0; it < 44; ++it) {
    if (f1 < f2) {
      hi = t2; t2 = t1; f2 = f1;
      t1 = hi - g * (hi - lo);
      f1 = signed_distance(p, a + t1 * (b - a), nullptr);
    } else {
      lo = t1; t1 = t2; f1 = f2;
      t2 = lo + g * (hi - lo);
      f2 = signed_distance(p, a + t2 * (b - a), nullptr);
    }
  }
  const double t = (lo + hi) / 2;
  const SimTK::Vec3 x_O = a + t * (b - a);
  SimTK::Vec3 n_O;
  const double d = signed_distance(p, x_O, &n_O);
  const double delta = o.radius - d;
  if (delta <= 0) return c;

  const SimTK::Vec3 n_G = X_GO.R() * n_O;
  const SimTK::Vec3 point_G = X_GO * (x_O - o.radius * n_O);
  const SimTK::Vec3 v_F = forearm.findStationVelocityInGround(s, ~X_GF * point_G);
  const SimTK::Vec3 v_O = obstacle.findStationVelocityInGround(s, ~X_GO * point_G);
  const SimTK::Vec3 v_rel = v_F - v_O;  // forearm relative to obstacle
  const double vn = ~v_rel * n_G;
  const double f_n = hunt_crossley(p.contact_stiffness, p.dissipation, delta, -vn);
  c.in_contact = true;
  c.point_G = point_G;
  c.normal_G = n_G;
  c.normal_force = f_n;
  c.penetration = delta;
  c.force_G = f_n * n_G + friction_force(p, f_n, v_rel - vn * n_G);
  return c;
}

class ObstacleContactForce : public SimTK::Force::Custom::Implementation {
 public:
  ObstacleContactForce(SimTK::MobilizedBody forearm, SimTK::MobilizedBody obstacle,
                       const ObstacleParams& p, const Segment& o, double table_height)
      : forearm_(forearm), obstacle_(obstacle), p_(p), o_(o), table_height_(table_height) {
    n_support_ = support_points(p_, support_);
  }

  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                 SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector&) const override {
    // Table: half-space z <= table_height, normal +z.
    const SimTK::Transform& X_GO = obstacle_.getBodyTransform(s);
    for (int k = 0; k < n_support_; ++k) {
      const SimTK::Vec3 p_G = X_GO * support_[k];
      const double delta = table_height_ - p_G[2];
      if (delta <= 0) continue;
      const SimTK::Vec3 v = obstacle_.findStationVelocityInGround(s, support_[k]);
      const double f_n = hunt_crossley(p_.table_stiffness, p_.dissipation, delta, -v[2]);
      SimTK::Vec3 f = friction_force(p_, f_n, SimTK::Vec3(v[0], v[1], 0));
      f[2] += f_n;
      obstacle_.applyForceToBodyPoint(s, support_[k], f, body_forces);
    }
    // Forearm: equal and opposite at the same world point.
    const ArmContact c = arm_contact(s, forearm_, obstacle_, p_, o_);
    if (!c.in_contact) return;
    const SimTK::Transform& X_GF = forearm_.getBodyTransform(s);
    forearm_.applyForceToBodyPoint(s, ~X_GF * c.point_G, c.force_G, body_forces);
    obstacle_.applyForceToBodyPoint(s, ~X_GO * c.point_G, -c.force_G, body_forces);
  }

  // The Hunt–Crossley elastic energy is not tracked (energy checks of the
  // arm alone stay valid without obstacles).
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  SimTK::MobilizedBody forearm_;
  SimTK::MobilizedBody obstacle_;
  ObstacleParams p_;
  Segment o_;
  double table_height_ = 0;
  std::array<SimTK::Vec3, kSupportPoints> support_;
  int n_support_ = 0;
};

ObstacleParams placed(ObstacleParams p, double x = kObstacleX) {
  const double inner_half_width =
      p.shape == ObstacleShape::kCylinder ? p.radius : p.half_sizes[1];
  p.position_xy = {x, kObstacleInnerY - inner_half_width};
  return p;
}

// A bin is longer along the arm than the bottle is wide: centred at
// kObstacleX its far end reached the hand (x ≈ −0.23 at the outward swing),
// which met it first, off the skin (contact at z ≈ 0.19 m of the forearm
// frame, the skin ends at 0.14). Narrow side to the arm and 2 cm towards
// the elbow, its face spans x = −0.21 … −0.09, under the skinned forearm.
constexpr double kBinX = -0.12;

ObstacleParams bin(const std::string& name, double water_kg) {
  ObstacleParams p;
  p.name = name;
  // ASSUMPTION: a small household plastic bin, 0.12 × 0.18 × 0.15 m outside
  // (3.2 L), narrow side towards the arm, 0.2 kg empty; the paper gives only
  // the water volume.
  p.mass = water_kg + 0.2;
  p.shape = ObstacleShape::kBox;
  p.half_sizes = {0.06, 0.09, 0.075};
  p.static_friction = 0.4;  // polypropylene on a wooden/laminate table
  p.dynamic_friction = 0.3;
  return placed(p, kBinX);
}

}  // namespace

void validate(const ObstacleParams& p) {
  auto positive = [&](const char* name, double v) {
    if (!(v > 0) || !std::isfinite(v)) bad(field(p, name), "finite and > 0", v);
  };
  auto non_negative = [&](const char* name, double v) {
    if (!(v >= 0) || !std::isfinite(v)) bad(field(p, name), "finite and >= 0", v);
  };
  positive("mass", p.mass);
  if (p.shape == ObstacleShape::kCylinder) {
    positive("radius", p.radius);
    positive("height", p.height);
  } else {
    positive("half_sizes[0]", p.half_sizes[0]);
    positive("half_sizes[1]", p.half_sizes[1]);
    positive("half_sizes[2]", p.half_sizes[2]);
  }
  for (double v : {p.position_xy[0], p.position_xy[1], p.yaw}) {
    if (!std::isfinite(v)) bad(field(p, "position_xy/yaw"), "finite", v);
  }
  positive("contact_stiffness", p.contact_stiffness);
  positive("table_stiffness", p.table_stiffness);
  non_negative("dissipation", p.dissipation);
  non_negative("dynamic_friction", p.dynamic_friction);
  if (!(p.static_friction >= p.dynamic_friction) || !std::isfinite(p.static_friction)) {
    bad(field(p, "static_friction"), ">= dynamic_friction", p.static_friction);
  }
  positive("transition_velocity", p.transition_velocity);
}

ObstacleParams water_bottle_1l() {
  ObstacleParams p;
  p.name = "water_bottle_1l";
  // 1 L of water = 1.0 kg; a 1 L PET bottle weighs ~35 g. ASSUMPTION: 0.08 m
  // diameter, 0.25 m tall (typical 1 L bottle; the paper gives no size).
  p.mass = 1.035;
  p.shape = ObstacleShape::kCylinder;
  p.radius = 0.04;
  p.height = 0.25;
  p.static_friction = 0.5;  // PET on a table
  p.dynamic_friction = 0.4;
  return placed(p);
}

ObstacleParams bin_2l() { return bin("bin_2l", 2.0); }
ObstacleParams bin_1_3l() { return bin("bin_1_3l", 1.3); }

SimTK::MobilizedBody add_obstacle_body(SimTK::SimbodyMatterSubsystem& matter, const ObstacleParams& p,
                                       double table_height) {
  validate(p);
  if (!std::isfinite(table_height)) bad("add_obstacle_body: table_height", "finite (m)", table_height);
  const SimTK::MassProperties mp =
      p.shape == ObstacleShape::kCylinder
          ? SimTK::MassProperties(p.mass, SimTK::Vec3(0),
                                  p.mass * SimTK::UnitInertia::cylinderAlongZ(p.radius,
                                                                              p.height / 2))
          : SimTK::MassProperties(p.mass, SimTK::Vec3(0),
                                  p.mass * SimTK::UnitInertia::brick(to_vec3(p.half_sizes)));
  SimTK::MobilizedBody::Free body(matter.updGround(), SimTK::Transform(),
                                  SimTK::Body::Rigid(mp), SimTK::Transform());
  body.setDefaultTransform(SimTK::Transform(
      SimTK::Rotation(p.yaw, SimTK::ZAxis),
      SimTK::Vec3(p.position_xy[0], p.position_xy[1], table_height + half_height(p))));
  return body;
}

void add_obstacle_contact_force(SimTK::GeneralForceSubsystem& forces, const SimTK::MobilizedBody& limb,
                                const Capsule& capsule, const SimTK::MobilizedBody& obstacle,
                                const ObstacleParams& p, double table_height) {
  const Segment g = segment(capsule);
  SimTK::Force::Custom(forces, new ObstacleContactForce(limb, obstacle, p, g, table_height));
}

namespace {
ContactInfo to_info(const ArmContact& c, const SimTK::Transform& X_GF) {
  ContactInfo info;
  if (!c.in_contact) return info;
  info.in_contact = true;
  info.point_in_forearm_frame = from_vec3(~X_GF * c.point_G);
  info.normal_in_forearm_frame = from_vec3(~X_GF.R() * c.normal_G);
  info.force_on_forearm_in_world = from_vec3(c.force_G);
  info.normal_force = c.normal_force;
  info.penetration = c.penetration;
  return info;
}
}  // namespace

ContactInfo capsule_contact(const SimTK::State& s, const SimTK::MobilizedBody& limb, const Capsule& capsule,
                            const SimTK::MobilizedBody& obstacle, const ObstacleParams& p) {
  // No validation here beyond segment()'s (fixed-cost, no allocation).
  return to_info(arm_contact(s, limb, obstacle, p, segment(capsule)), limb.getBodyTransform(s));
}

struct ArmScene::Impl {
  std::vector<SimTK::MobilizedBody> bodies;
  Segment forearm;
  mutable SimTK::State scratch;
};

ArmScene::ArmScene(const ArmParams& arm_params, const std::vector<ObstacleParams>& obstacles,
                   const SceneOptions& options, const ArmSimOptions& sim_options)
    : arm_(arm_params, sim_options),
      options_(options),
      obstacles_(obstacles),
      impl_(std::make_unique<Impl>()) {
  auto check = [](const char* name, double v, bool ok) {
    if (!ok || !std::isfinite(v)) {
      bad(std::string("SceneOptions: ") + name, "finite and > 0", v);
    }
  };
  check("forearm_radius", options_.forearm_radius, options_.forearm_radius > 0);
  check("forearm_length", options_.forearm_length, options_.forearm_length > 0);
  if (!std::isfinite(options_.table_height)) {
    bad("SceneOptions: table_height", "finite", options_.table_height);
  }
  Capsule capsule;
  capsule.b = {0, 0, options_.forearm_length};
  capsule.radius = options_.forearm_radius;
  impl_->forearm = segment(capsule);
  for (const ObstacleParams& p : obstacles_) {
    SimTK::MobilizedBody body = add_obstacle_body(arm_.upd_matter(), p, options_.table_height);
    impl_->bodies.push_back(body);
    SimTK::Force::Custom(arm_.upd_forces(), new ObstacleContactForce(arm_.forearm(), body, p, impl_->forearm,
                                                                     options_.table_height));
  }
  arm_.finalize_topology();
  impl_->scratch = arm_.state();
}

ArmScene::~ArmScene() = default;

void ArmScene::step(double dt) {
  arm_.step(dt);
  arm_.system().realize(arm_.state(), SimTK::Stage::Acceleration);
}

const ObstacleParams& ArmScene::obstacle(int i) const {
  if (i < 0 || i >= num_obstacles()) {
    throw std::out_of_range("ArmScene: obstacle index must be in [0, " +
                            std::to_string(num_obstacles() - 1) + "], got " + std::to_string(i));
  }
  return obstacles_[i];
}

Pose ArmScene::obstacle_pose(int i) const {
  obstacle(i);
  const SimTK::Transform& X = impl_->bodies[i].getBodyTransform(arm_.state());
  Pose pose;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.R[3 * r + c] = X.R().asMat33()(r, c);
    pose.p[r] = X.p()[r];
  }
  return pose;
}

Vec3 ArmScene::obstacle_velocity(int i) const {
  obstacle(i);
  return from_vec3(impl_->bodies[i].getBodyOriginVelocity(arm_.state()));
}

ContactInfo ArmScene::contact(int i) const {
  const ObstacleParams& p = obstacle(i);
  const SimTK::State& s = arm_.state();
  return to_info(arm_contact(s, arm_.forearm(), impl_->bodies[i], p, impl_->forearm),
                 arm_.forearm().getBodyTransform(s));
}

ContactInfo ArmScene::contact_at(int i, const ArmModel::Vec& q) const {
  const ObstacleParams& p = obstacle(i);
  // Only library (non-inline) State accessors here: Simbody 3.7's inline
  // State::updQ()/updU() instantiate StateImpl internals in our object
  // files, which interpose on libSimTKcommon's and crash in Release.
  SimTK::State& s = impl_->scratch;
  s = arm_.state();
  for (int j = 0; j < kArmDof; ++j) {
    arm_.link(j).setOneQ(s, 0, q[j]);
    arm_.link(j).setOneU(s, 0, 0.0);
  }
  for (const SimTK::MobilizedBody& b : impl_->bodies) {
    b.setUToFitVelocity(s, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
  }
  arm_.system().realize(s, SimTK::Stage::Velocity);
  return to_info(arm_contact(s, arm_.forearm(), impl_->bodies[i], p, impl_->forearm),
                 arm_.forearm().getBodyTransform(s));
}

}  // namespace skinwbc::sim
