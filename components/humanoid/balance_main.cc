/// skinwbc_balance: Yamane's balance controller as a process (III-A).
///
/// Reads:  dynamics (DynamicsTerms) — the COM, its velocity and the
///         reference COM of the cycle; the measured contact wrenches
/// Writes: balance (BalanceCommand) — the desired COP for the cycle
///
/// The 3-D two-joint inverted pendulum on a mobile base (8 states,
/// components/balance/balance_controller.h) with the pendulum length set
/// to the COM height of the first cycle. `design = pole_placement` puts
/// the closed-loop poles at `poles` (the paper's −70, −69.5, −69.3, −69.8,
/// −5, −4.8, −4.7, −4.9 by default); `design = lqr` uses LQR instead. The
/// pendulum's base, the COP, starts at the measured COP of the first cycle
/// and then follows the controller's own desired COP (`cop_input =
/// desired`, the default) or the measured one (`cop_input = measured`). A
/// desired COP is clamped to `cop_box` about the first COP (`clamp_cop`). A
/// sample the controller refuses (non-finite, COM not above the COP) is
/// counted as rejected and the previous command repeated, so the loop
/// never stalls and nothing non-finite is sent.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "components/balance/balance_controller.h"
#include "components/humanoid/foot_wrench.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/node.h"
#include "components/runtime/swap.h"

using namespace skinwbc;
using runtime::monotonic_ns;

namespace {
bool measured_cop(const msg::DynamicsTerms& d, Eigen::Vector2d& cop) {
  humanoid::Vector6 w[2];
  Eigen::Vector3d pt[2];
  for (int f = 0; f < 2; ++f) {
    for (int k = 0; k < 6; ++k) w[f][k] = d.measured_wrench()[static_cast<std::size_t>(6 * f + k)];
    for (int k = 0; k < 3; ++k) pt[f][k] = d.contact_point()[static_cast<std::size_t>(3 * f + k)];
  }
  return humanoid::center_of_pressure(w, pt, 2, cop);
}
}  // namespace

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "balance", [](runtime::Node& node) {
    auto& p = node.params();
    balance::BalanceControllerConfig cfg;
    cfg.dt = p.get_double("dt", 0.002, 1e-5, 0.1);  // the sim's dt
    const std::string design = p.get_choice("design", "pole_placement", {"pole_placement", "lqr"});
    cfg.design = design == "lqr" ? balance::GainDesign::kLqr : balance::GainDesign::kPolePlacement;
    {
      const auto def = balance::yamane_poles();
      std::vector<double> d;
      for (int i = 0; i < def.size(); ++i) d.push_back(def[i].real());
      const auto poles = p.get_vector("poles", d, static_cast<std::size_t>(def.size()), -1e4, -1e-3);
      for (int i = 0; i < def.size(); ++i) cfg.poles[i] = std::complex<double>(poles[static_cast<std::size_t>(i)], 0.0);
    }
    const auto q_diag = p.get_vector("lqr_q", {100, 100, 100, 100, 1, 1, 1, 1}, 8, 0.0, 1e9);
    const double r = p.get_double("lqr_r", 0.01, 1e-9, 1e9);
    cfg.lqr_q = balance::PendulumA::Zero();
    for (int i = 0; i < 8; ++i) cfg.lqr_q(i, i) = q_diag[static_cast<std::size_t>(i)];
    cfg.lqr_r = Eigen::Matrix2d::Identity() * r;
    const bool cop_measured = p.get_choice("cop_input", "desired", {"desired", "measured"}) == "measured";
    // A support box for the desired COP: x_min y_min x_max y_max, m, about
    // the first cycle's COP (off unless clamp_cop).
    // On by default: a desired COP outside the feet is one no contact force
    // can give, and an unclamped pendulum that cannot be balanced runs away.
    const bool clamp = p.get_bool("clamp_cop", true);
    const auto box = p.get_vector("cop_box", {-0.08, -0.12, 0.10, 0.12}, 4, -2.0, 2.0);
    auto in = node.reader<msg::DynamicsTerms>(p.get_string("dynamics_topic", "dynamics"), runtime::qos::kControl);
    auto out = std::make_unique<runtime::SlotOutput<msg::BalanceCommand>>(node, p.get_string("balance_topic", "balance"));
    const int expect_readers = static_cast<int>(p.get_int("expect_readers", 1, 0, 64));
    p.finish();

    node.require(*in, 1, "reader");
    node.require(*out, expect_readers, "writer");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*in);
    runtime::PendingSample<msg::DynamicsTerms> dyn;
    std::unique_ptr<balance::BalanceController> ctl;
    balance::BalanceInput bi;
    balance::BalanceOutput bo;
    msg::BalanceCommand cmd{};
    Eigen::Vector2d cop = Eigen::Vector2d::Zero();
    std::uint64_t refused = 0;
    // A sample refused: counted, and said on stderr the first time and
    // every 1000th (called while the exception saying why is alive).
    auto refuse = [&](std::uint64_t cycle, const char* why) {
      node.count_rejected();
      if (++refused == 1 || refused % 1000 == 0) {
        std::fprintf(stderr, "balance: cycle %llu refused (%llu so far): %s\n", static_cast<unsigned long long>(cycle),
                     static_cast<unsigned long long>(refused), why);
      }
    };
    while (node.ok()) {
      if (!wait.wait(std::chrono::milliseconds(100))) {
        node.tick();
        continue;
      }
      node.count_missed(dyn.drain(*in));
      if (!dyn.pending()) continue;
      const msg::DynamicsTerms& d = dyn.get();
      dyn.clear();
      if (ctl && d.cycle() == cmd.cycle()) {
        // A re-sent cycle: the same answer again; the pendulum's state
        // (its base velocity) advances once per cycle.
        cmd.stamp_ns(monotonic_ns());
        out->write(cmd);
        continue;
      }
      const auto t0 = monotonic_ns();
      for (int k = 0; k < 3; ++k) {
        bi.com[k] = d.com()[static_cast<std::size_t>(k)];
        bi.com_velocity[k] = d.com_velocity()[static_cast<std::size_t>(k)];
        bi.com_reference[k] = d.com_reference()[static_cast<std::size_t>(k)];
      }
      Eigen::Vector2d measured;
      const bool have_measured = measured_cop(d, measured);
      if (!ctl) {
        try {
          balance::check_pendulum_input(bi);
        } catch (const std::invalid_argument& e) {
          // No pendulum to build from this sample (a replacement joining a
          // shaking stance sees one now and then): refused, wait for the next.
          refuse(d.cycle(), e.what());
          continue;
        }
      }
      if (!ctl && !cop_measured && out->role() == runtime::SwapRole::kShadow &&
          out->incumbent_at(d.cycle() - 1) == nullptr) {
        // A replacement starts tracking from the incumbent's COP of the
        // cycle before; its sample can come after this cycle's dynamics
        // (two writers, no order between them): start on the next cycle.
        continue;
      }
      try {
        if (!ctl) {
          // Built on the first valid sample (allocates once): L = the COM height.
          cfg.pendulum.length = bi.com.z();
          if (!have_measured) measured = bi.com.head<2>();
          if (clamp) {
            cfg.clamp_cop = true;
            cfg.cop_min = measured + Eigen::Vector2d(box[0], box[1]);
            cfg.cop_max = measured + Eigen::Vector2d(box[2], box[3]);
          }
          ctl = std::make_unique<balance::BalanceController>(cfg);
          cop = measured;
        }
        if (cop_measured && have_measured) {
          cop = measured;
        } else if (out->role() == runtime::SwapRole::kShadow) {
          // Tracking mode, from the first sample on: the COP the loop is
          // given is the incumbent's of the cycle before (a replacement
          // starting from the measured COP, or from an older sample of the
          // incumbent's, answered 1-2 mm off).
          if (const msg::BalanceCommand* inc = out->incumbent_at(d.cycle() - 1))
            cop = Eigen::Vector2d(inc->cop()[0], inc->cop()[1]);
        }
        bi.cop = cop;
        ctl->update(bi, bo);
        cop = bo.cop_desired;
      } catch (const std::invalid_argument& e) {
        if (!ctl) throw;  // a valid first sample it cannot balance: a configuration error
        refuse(d.cycle(), e.what());  // the previous command goes out again
      } catch (const std::runtime_error& e) {
        refuse(d.cycle(), e.what());
      }
      cmd.cop({cop.x(), cop.y()});
      cmd.com_reference({bi.com_reference.x(), bi.com_reference.y(), bi.com_reference.z()});
      for (int i = 0; i < 8; ++i) cmd.state()[static_cast<std::size_t>(i)] = bo.state[i];
      cmd.flags(bo.cop_clamped ? 1u : 0u);
      cmd.cycle(d.cycle());
      cmd.sim_time(d.sim_time());
      cmd.stamp_ns(monotonic_ns());
      out->write(cmd);
      const auto t1 = monotonic_ns();
      node.cycle_done(d.cycle(), d.sim_time(), t1 - t0, t1 - d.source_stamp_ns());
    }
  });
}
