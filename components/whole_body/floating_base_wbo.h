#pragma once
/// @file
/// Yamane's floating-base whole-body optimisation, solved analytically
/// (Yamane, Anderson & Hodgins, "Controlling humanoid robots with human
/// motion data: experimental validation", secs. III-B, IV-B, IV-C, IV-D).
///
/// @verbatim
///                       ┌──────────────────────────────────────┐
///   M, c+g, h, J_c  ──▶ │                                      │ ──▶ τ_J   (nj)
///   r_i, r_b, COP_i0──▶ │ FloatingBaseWbo::solve               │ ──▶ f_c   (6 N_c)
///   q̈̂' (eq. 2)      ──▶ │ min Z_b + Z_q + Z_p  s.t. eq. (19)   │ ──▶ q̈     (predicted)
///   f_act, dt (17)  ──▶ │                                      │ ──▶ Z terms, status
///                       └──────────────────────────────────────┘
/// @endverbatim
///
/// Unknowns x = [τ_J; f_c]. The equation of motion with the model-error
/// terms,
///   M q̈ + c + g + h + J_cᵀ Δf = S τ_J + J_cᵀ f_c                 Yamane eq. (19)
/// with S = [0_{6×nj}; I_nj], gives q̈ affine in x:
///   q̈ = Y x − a,   Y = M⁻¹ [S  J_cᵀ],   a = M⁻¹ (c + g + h + J_cᵀ Δf)
/// so that the cost
///   Z = Z_b + Z_q + Z_p                                          Yamane eq. (18)
///   Z_b = ½ f_cᵀ Pᵀ W_b P f_c,        P = C T                   eqs. (5)-(8)
///   Z_q = ½ (q̈̂' − q̈)ᵀ W_q (q̈̂' − q̈)                            eq. (9)
///   Z_p = ½ f_cᵀ P_fᵀ W_p P_f f_c,    P_f = diag(C_fi T_i)      eqs. (15), (16)
/// is a quadratic ½ xᵀ H x + gᵀ x + z0 whose minimiser solves H x = −g
/// ("an analytical solution", sec. III-B), with
///   H = Yᵀ W_q Y + blkdiag(0, Pᵀ W_b P + P_fᵀ W_p P_f + ε N)
///   g = −Yᵀ W_q (q̈̂' + a).
/// ε N is a small Tikhonov term (Options::regularization, relative to the
/// mean diagonal of H's f_c block) on the internal wrench only: with two
/// feet the cost does not fix all of f_c — an internal wrench between the
/// feet (zero net force and moment, so invisible to Z_q and Z_b; 6-D) is
/// only partly seen by Z_p's four rows, leaving a squeeze along the feet's
/// line and an opposed yaw twist — and ε picks the smallest internal
/// wrench instead of an arbitrary one. N = I − T⁺ T projects onto the null
/// space of T (eq. 6), so ε does not pull on the net contact wrench
/// directly (a plain ε I on f_c would: at ε = 1e-9 it biased q̈ by
/// ~1e-4 m/s² in the static test); it only trades with Z_p, moving the optimum by O(ε / w_p) (the
/// static test sees < 1e-5 m/s² and < 1e-4 m g at the default). τ_J needs
/// no term (Z_q fixes it: M⁻¹ S has full column rank). It adds
/// ½ ε ‖N f_c‖² (reported as z_reg) to Z.
///
/// Moment about a point: C of eq. (8) and C_fi of eq. (16) are meant to give
/// the horizontal moment about the desired COP r_b (resp. the initial COP of
/// foot i), which is zero when the COP is there. For a wrench (F, N) about
/// the world origin that moment is N − r_b × F, whose x, y rows are
/// N_x − r_by F_z and N_y + r_bx F_z: the F_z entries of eqs. (8), (16) as
/// printed have the opposite sign. We implement the moment about the point
/// (the text's definition); the tests check that the COP lands on r_b.
/// The points r_b and COP_i0 lie on the ground plane z = Options::ground_height.
///
/// Model uncertainty (sec. IV-B): Options::mass_diagonal_scale multiplies
/// the diagonal of the M given (1.3 in sec. V-A; 1 by default). h is the
/// initial external-force estimate of eq. (14) (estimate_h()); the COM
/// offset of sec. IV-B belongs to the balance controller (it moves r_b) and
/// does not appear here.
///
/// Contact-force feedback (sec. IV-C): Δf = K_I ∫ (f_act − f_opt) dt, eq.
/// (17), with only f_z and the two horizontal moments of each foot fed back
/// (ContactForceIntegrator). Each solve() first integrates
/// (f_act − f_opt_prev) · dt, f_act being this cycle's measurement and
/// f_opt_prev the previous cycle's optimum — the command that produced the
/// measurement — then uses the new Δf in eq. (19). dt = 0, or no previous
/// optimum, skips the integration. reset_force_feedback() clears it (e.g. at
/// the hand-over from the posture controller).
///
/// Conventions: u = [base ω (3, world); base v (3, world); q̇_J (nj)];
/// contact i has f_i = [force (3, world); moment (3, world) about r_i] and
/// J_c rows [linear velocity of r_i (3); angular velocity (3)].
///
/// Failure: sizes that do not match the construction throw
/// std::invalid_argument naming the field (a wiring error). Values are
/// checked per cycle: NaN/Inf in an input, an M that is not positive
/// definite, a J_c whose rows are (numerically) dependent, or a failed
/// factorisation return a status other than kOk and the fallback command:
/// τ_J = WboInput::fallback_torque (the caller's safe command, e.g. the PD
/// posture torque τ_PD; zeros if that is not finite either), f_c = 0,
/// q̈ = 0, Z terms 0. Outputs are never NaN. A failed cycle leaves the
/// integrator and the previous optimum as they were.
///
/// Real time: construction preallocates every workspace; solve() allocates
/// nothing (tested with tests/support/alloc_counter.h). Cost: one Cholesky of
/// M (nu³/3), two triangular solves with nj + 6 N_c right-hand sides, one
/// (nj + 6 N_c)² nu product and one Cholesky of H — about 0.2 Mflop for
/// nu = 34, N_c = 2: ~40 µs of CPU per solve() on the project's 2-core
/// machine (skinwbc_wbo_bench).

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace skinwbc::whole_body {

/// Weights and gains (Yamane sec. V-A unless said).
struct WboOptions {
  Eigen::Vector2d w_b = Eigen::Vector2d::Ones();  ///< diagonal of W_b (eq. 5): 1
  double w_q = 1.0;                               ///< W_q = w_q I (eq. 9): 1 ...
  Eigen::VectorXd w_q_per_dof;                    ///< ... or its diagonal (size nu) if non-empty
  double w_p = 0.001;                             ///< W_p = w_p I (eq. 15): 0.001
  double k_i = 10.0;                              ///< K_I of eq. (17) on f_z, N_x, N_y of each foot: 10
  double mass_diagonal_scale = 1.0;               ///< M_ii ← s M_ii (sec. IV-B/V-A: 1.3)
  double regularization = 1e-10;                  ///< ε / mean(diag H_ff) (Tikhonov on f_c, see file comment)
  double ground_height = 0.0;                     ///< z of the ground plane holding r_b, COP_i0
  double jacobian_rank_tolerance = 1e-10;         ///< J_c singular when min/max pivot of J_c J_cᵀ below this
};

enum class WboStatus {
  kOk = 0,
  kNonFiniteInput,      ///< NaN/Inf in an input
  kMassMatrixNotPd,     ///< Cholesky of the (scaled) M failed
  kSingularJacobian,    ///< J_c J_cᵀ (numerically) singular
  kFactorizationFailed, ///< Cholesky of H failed, or the solution was not finite
  kQpInfeasible,        ///< ContactQp: the constraints admit no point
  kQpIterationLimit,    ///< ContactQp: max_iterations reached
};

const char* to_string(WboStatus status);

/// Inputs of one cycle. Make one with FloatingBaseWbo::make_input() (right
/// sizes, zero h, f_act, fallback) and overwrite its fields each cycle:
/// assigning same-sized Eigen objects does not allocate. J̇_c u is not here:
/// it enters through eq. (2) (ContactConsistency in tracking.h), which
/// makes desired_acceleration contact-consistent before the solve.
struct WboInput {
  Eigen::MatrixXd mass_matrix;          ///< M (nu × nu), from the ID model
  Eigen::VectorXd bias;                 ///< c + g (nu)
  Eigen::VectorXd external_force;       ///< h of eq. (14) (nu); zero if unknown
  Eigen::MatrixXd contact_jacobian;     ///< J_c (6 N_c × nu)
  Eigen::Matrix3Xd contact_points;      ///< r_i (3 × N_c), world, m
  Eigen::Vector2d desired_cop = Eigen::Vector2d::Zero();  ///< r_b (x, y), from the balance controller
  Eigen::Matrix2Xd initial_cops;        ///< COP_i0 (2 × N_c), eq. (16)
  Eigen::VectorXd desired_acceleration; ///< q̈̂' (nu), eq. (2)
  Eigen::VectorXd measured_wrenches;    ///< f_act (6 N_c), eq. (17)
  double dt = 0.0;                      ///< s since the previous cycle (0 = no integration)
  Eigen::VectorXd fallback_torque;      ///< τ_J to output when the solve fails (nj)
};

struct WboOutput {
  Eigen::VectorXd joint_torque;     ///< τ_J (nj), N m
  Eigen::VectorXd contact_wrenches; ///< f_c (6 N_c)
  Eigen::VectorXd acceleration;     ///< predicted q̈ (nu) from eq. (19)
  Eigen::VectorXd delta_f;          ///< Δf of eq. (17) used this cycle (6 N_c)
  double z_b = 0, z_q = 0, z_p = 0; ///< eqs. (5), (9), (15)
  double z_reg = 0;                 ///< ½ ε ‖N f_c‖²
  double objective = 0;             ///< z_b + z_q + z_p + z_reg
  WboStatus status = WboStatus::kOk;
  int qp_iterations = 0;            ///< ContactQp only
  int active_constraints = 0;       ///< ContactQp only
};

/// Eq. (17) with Yamane's selection: Δf = K_I ∫ (f_act − f_opt) dt on the
/// vertical force and the two horizontal moments of each contact (entries
/// 2, 3, 4 of each 6-D wrench); the other entries of Δf stay zero.
class ContactForceIntegrator {
 public:
  /// n_contacts ≥ 1, k_i ≥ 0 (throws std::invalid_argument otherwise).
  ContactForceIntegrator(int n_contacts, double k_i);
  void reset() {
    integral_.setZero();
    delta_f_.setZero();
  }
  /// integral += sel(error) · dt, error = f_act − f_opt (6 N_c). Throws on a
  /// size mismatch or dt < 0; ignores (returns false) a non-finite error or dt.
  bool update(const Eigen::Ref<const Eigen::VectorXd>& error, double dt);
  /// Δf = K_I · integral (6 N_c).
  const Eigen::VectorXd& delta_f() const { return delta_f_; }
  const Eigen::VectorXd& integral() const { return integral_; }
  static bool is_fed_back(int wrench_entry) { return wrench_entry >= 2 && wrench_entry <= 4; }

 private:
  double k_i_;
  Eigen::VectorXd integral_, delta_f_;
};

/// The 2 s hand-over of sec. V-A: τ = (1 − s) τ_PD + s τ_opt with
/// s(t) = 10 x³ − 15 x⁴ + 6 x⁵, x = clamp(t / T, 0, 1): s goes from 0 to 1
/// with zero slope and curvature at both ends (no torque step or kink).
class PostureBlend {
 public:
  explicit PostureBlend(double blend_time = 2.0);  ///< T > 0, s
  double blend_time() const { return blend_time_; }
  /// s(t) for t = time since the hand-over began (s = 0 for t ≤ 0, 1 for t ≥ T).
  double weight(double t) const;
  /// out = (1 − s) τ_PD + s τ_opt. A non-finite τ_opt (or NaN t) gives τ_PD;
  /// sizes must match (throws). No allocation.
  void blend(double t, const Eigen::Ref<const Eigen::VectorXd>& tau_pd,
             const Eigen::Ref<const Eigen::VectorXd>& tau_opt, Eigen::Ref<Eigen::VectorXd> out) const;

 private:
  double blend_time_;
};

/// The inertia each actuated joint's own motor meets with every other DoF
/// free, the floating base included: I_j = 1 / (M⁻¹)_{6+j,6+j}, the joint
/// part of u = [ω; v; q̇]. It is the least inertia the joint can face in any
/// contact state: a contact only takes freedom away (the contact-consistent
/// inverse inertia M⁻¹ − M⁻¹J_cᵀ(J_c M⁻¹J_cᵀ)⁻¹J_c M⁻¹ is ≤ M⁻¹). A joint
/// damper K_D sampled every dt and held over it is stable on an inertia I
/// only while K_D dt / I < 2, so posture gains scaled by I_j (K_D = 2ζω I_j)
/// keep that ratio at 2ζω dt whatever the feet do. M_jj, the inertia with
/// every other DoF locked, is 20–47× larger on Atlas's back and hip
/// pitches (13.5 against 0.44 kg m² on back_bky): gains scaled by it drove
/// those joints into a limit cycle at the Nyquist rate, ±400 N m on the hip
/// pitches, for the first 1.5 s of every stand (docs/YAMANE.md).
class JointEffectiveInertia {
 public:
  explicit JointEffectiveInertia(int nu);  ///< nu = 6 + n_joints > 6; throws otherwise
  /// I_j for the nu − 6 joints of `mass_matrix` (nu × nu, symmetric) into
  /// `out`. Returns false (out untouched) if M is not positive definite or
  /// not finite; throws on a size mismatch. No allocation.
  bool compute(const Eigen::Ref<const Eigen::MatrixXd>& mass_matrix, Eigen::Ref<Eigen::VectorXd> out);

 private:
  int nu_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd unit_, inertia_;
};

/// The quadratic ½ xᵀ H x + gᵀ x + z0 that solve() minimises, x = [τ_J; f_c].
struct WboQuadratic {
  Eigen::MatrixXd hessian;   ///< H (nx × nx), nx = nj + 6 N_c
  Eigen::VectorXd gradient;  ///< g (nx)
  double constant = 0.0;     ///< z0 = ½ (q̈̂' + a)ᵀ W_q (q̈̂' + a)
};

class FloatingBaseWbo {
 public:
  using Options = WboOptions;

  /// nj ≥ 1 actuated joints, n_contacts ∈ {1, 2, ...} 6-D contacts. Throws
  /// std::invalid_argument on bad sizes or options (negative weights,
  /// w_q_per_dof of the wrong size, mass scale ≤ 0).
  FloatingBaseWbo(int nj, int n_contacts, Options options = {});

  int nj() const { return nj_; }
  int nu() const { return nu_; }
  int n_contacts() const { return nc_; }
  int nx() const { return nx_; }
  const Options& options() const { return options_; }

  WboInput make_input() const;
  WboOutput make_output() const;

  /// One cycle: eq. (17) update, eq. (19) elimination, analytic minimiser of
  /// eq. (18). Returns out.status. No allocation.
  WboStatus solve(const WboInput& in, WboOutput& out);

  /// Eq. (14): h = S τ_J⁰ + J_c(q₀)ᵀ f_c⁰ − g(q₀) from a stationary initial
  /// state (τ_J⁰: nj, J_c: m × nu, f_c⁰: m, g: nu). Throws on sizes or
  /// non-finite values. Allocates (run once, not in the loop).
  static Eigen::VectorXd estimate_h(const Eigen::VectorXd& joint_torque0, const Eigen::MatrixXd& contact_jacobian0,
                                    const Eigen::VectorXd& contact_wrenches0, const Eigen::VectorXd& gravity0);

  void reset_force_feedback();
  const ContactForceIntegrator& force_integrator() const { return integrator_; }

  // -- pieces, for ContactQp and the tests ------------------------------------
  /// Validates sizes (throws) and values (status), updates eq. (17) and
  /// builds the quadratic of the current cycle. No allocation.
  WboStatus prepare(const WboInput& in);
  const WboQuadratic& quadratic() const { return quad_; }
  /// N = I − T⁺ T of the last prepare(): projector onto internal wrenches.
  const Eigen::MatrixXd& internal_wrench_projector() const { return internal_; }
  /// The Tikhonov ε of the last prepare() (absolute).
  double regularization_used() const { return eps_; }
  /// Fills out from x = [τ_J; f_c] (q̈, Z terms, status kOk) and remembers
  /// f_c as f_opt for the next eq. (17) update. No allocation.
  WboStatus finish(const Eigen::Ref<const Eigen::VectorXd>& x, WboOutput& out);
  /// Writes the fallback command with `status` (see file comment).
  WboStatus fail(WboStatus status, const WboInput& in, WboOutput& out) const;
  /// Validates sizes of in and out against the construction (throws).
  void check_sizes(const WboInput& in) const;
  void check_sizes(const WboOutput& out) const;

 private:
  int nj_, nc_, nu_, m_, nx_;
  Options options_;
  Eigen::VectorXd w_q_;       // diagonal of W_q (nu)
  Eigen::VectorXd sqrt_w_q_;  // its square root
  ContactForceIntegrator integrator_;
  Eigen::VectorXd f_opt_prev_;
  bool have_prev_ = false;

  // Workspaces (preallocated).
  Eigen::MatrixXd m_scaled_;                // M with the diagonal scale
  Eigen::LLT<Eigen::MatrixXd> llt_m_;       // M = L Lᵀ
  Eigen::MatrixXd y_;                       // M⁻¹ [S J_cᵀ] (nu × nx), then W_q^½ of it
  Eigen::MatrixXd yw_;                      // W_q^½ Y
  Eigen::VectorXd a_;                       // M⁻¹ (c + g + h + J_cᵀ Δf)
  Eigen::VectorXd b_;                       // c + g + h + J_cᵀ Δf, then scratch
  Eigen::VectorXd t_;                       // W_q^½ (q̈̂' + a)
  Eigen::MatrixXd p_;                       // P (2 × m), eqs. (6)-(8)
  Eigen::MatrixXd pf_;                      // P_f (2 N_c × m), eq. (16)
  Eigen::MatrixXd gram_;                    // J_c J_cᵀ
  Eigen::LDLT<Eigen::MatrixXd> ldlt_gram_;
  Eigen::LLT<Eigen::MatrixXd> llt_h_;
  Eigen::VectorXd x_;
  Eigen::VectorXd qdd_err_;
  Eigen::Vector2d moment2_;
  Eigen::VectorXd err_;                     // f_act − f_opt_prev
  Eigen::MatrixXd pw_;                      // W_b P
  Eigen::MatrixXd t6_, tt_, x6_;            // T (6 × m), T Tᵀ, (T Tᵀ)⁻¹ T
  Eigen::LLT<Eigen::MatrixXd> llt6_;
  Eigen::MatrixXd internal_;                // N = I − T⁺ T (m × m)
  WboQuadratic quad_;
  double eps_ = 0.0;
};

/// Horizontal (x, y) moment about the point (px, py, z_ground) of the wrench
/// f_i = [F; N about r_i]: the 2 × 6 block P_i = C T_i of eqs. (7), (8), (16),
/// written into `block` (2 × 6).
void moment_about_point_block(const Eigen::Vector3d& r_i, const Eigen::Vector2d& point, double z_ground,
                              Eigen::Ref<Eigen::Matrix<double, 2, 6>> block);

}  // namespace skinwbc::whole_body
