/// skinwbc_wbo: the whole-body optimizer. Fixed-base modes here; the
/// humanoid's `mode = floating_base` in floating_base_node.cc.
///
/// Reads:  joint_state (JointState), reference (ReferenceSample),
///         tau_id (JointTorques, modes pd_id, pd_id_cm),
///         tau_cm (ContactTorque from each of n_experts experts, mode pd_id_cm)
/// Writes: torque_command (TorqueCommand) — one per joint-state cycle,
///         tracking (TrackingReport) — every `report_every` cycles and at exit,
///         control_terms (ControlTerms) — each served cycle's τ_PD, τ_ID, τ_CM
///         and u beside q, q_des (`publish_terms`, default true)
///
///   mode pd:     u = K_P (q_des − q) + K_D (q̇_des − q̇)     Calandra eq. (12) without τ_ID
///   mode pd_id:  u = τ_ID + K_P (q_des − q) + K_D (q̇_des − q̇)  Calandra eq. (12), τ_ID from
///                the ID model process, joined by cycle like the reference
///   mode pd_id_cm: u = τ_ID + τ_PD + Σ_{j active} τ_CM,j       Calandra eqs. (13), (6): every
///                expert publishes each cycle (zero when inactive); the command
///                waits for all n_experts of the cycle
///
/// References, τ_ID and τ_CM are joined to states by cycle. In `sync =
/// lockstep` the command for cycle k waits for each of cycle k
/// (deterministic); in `sync = latest` it uses each one's sample of cycle k
/// if it is there, else — once `join_deadline` (0.5) of the sim's period
/// has passed since the cycle's state is published when the sim is
/// quick, or at once for an input whose producer is dead — the newest
/// older one, and the cycle is counted as late. The wait lets the optimizer
/// sit above its producers on their CPU (a replacement's start-up then
/// cannot delay it): it blocks while they answer the state, where without
/// it (`join_deadline = 0`) it joined the cycle before's τ_ID in every
/// cycle (1 248 of 1 250 at 250 Hz). The deadline is a point of the sim's
/// cycle (runtime::JoinDeadline): τ_CM comes about 1 ms after the state at
/// 250 Hz (the sim's sensors, the readers, the gating, the expert), which a
/// fixed 500 µs from the optimizer's wake-up never waited for; and a state
/// published late leaves less to wait, not the same again.
///
/// Supervision (runtime/peer_health.h, docs/SUPERVISION.md): an input whose
/// producers the supervisor reports dead (transitively) is not waited for:
/// no tau_cm -> PD+ID, no tau_id -> PD only, no reference -> the last one
/// held. Such a cycle is counted as degraded (printed at exit, ControlTerms
/// flags bit 1) and the status flag kDegraded is set while it lasts. In
/// `sync = latest` an input whose newest sample is more than `stale_cycles`
/// older than the served cycle is degraded the same way. While the producer
/// lives, lock-step waits for it as before, so a run stays deterministic.
/// A state with NaN/Inf or the wrong joint
/// count is rejected and counted; no command is sent for it, so the sim's
/// watchdog decides. The command is clamped to ±tau_max and checked finite.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "components/control/joint_pd.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/node.h"
#include "components/runtime/peer_health.h"
#include "components/wbo/floating_base_node.h"

using namespace skinwbc;
using runtime::monotonic_ns;

namespace {

std::vector<std::string> split_names(const std::string& s, std::size_t n) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size() && !s.empty()) {
    const auto end = s.find(',', start);
    out.push_back(s.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  for (std::size_t j = out.size(); j < n; ++j) out.push_back("joint" + std::to_string(j));
  out.resize(n);
  return out;
}

void fill_report(const control::TrackingStats& stats, std::uint64_t cycle, double sim_time,
                 msg::TrackingReport& r) {
  r.cycle(cycle);
  r.sim_time(sim_time);
  r.stamp_ns(monotonic_ns());
  r.samples(stats.samples());
  r.n_joints(static_cast<uint32_t>(stats.size()));
  for (std::size_t j = 0; j < stats.size(); ++j) {
    r.mean_abs_error()[j] = stats.mean_abs(j);
    r.rms_error()[j] = stats.rms(j);
    r.max_abs_error()[j] = stats.max_abs(j);
  }
}

}  // namespace

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "wbo", [](runtime::Node& node) {
    auto& p = node.params();
    // PD+ID+CM (eq. 13) comes with the GP contact experts; floating_base is
    // the humanoid's (Yamane et al.), in floating_base_node.cc.
    const std::string mode = p.get_choice("mode", "pd", {"pd", "pd_id", "pd_id_cm", "floating_base"});
    if (mode == "floating_base") {
      wbo::run_floating_base(node);
      return;
    }
    const auto n = static_cast<std::size_t>(p.get_int("n_joints", 4, 1, msg::kMaxJoints));
    const bool with_id = mode != "pd";
    const bool with_cm = mode == "pd_id_cm";
    constexpr std::size_t kMaxExperts = 8;
    const auto n_experts = static_cast<std::size_t>(p.get_int("n_experts", 1, 1, kMaxExperts));
    const bool lockstep = p.get_choice("sync", "lockstep", {"lockstep", "latest"}) == "lockstep";
    // Real-time mode: an input this many cycles older than the state is stale.
    const auto stale_cycles = static_cast<std::uint64_t>(p.get_int("stale_cycles", 20, 1, 1'000'000));
    // Real-time mode: until what fraction of the period into the sim's
    // cycle (runtime::JoinDeadline) to wait for τ_ID, τ_CM and the
    // reference of the state's own cycle before joining older ones (late).
    const double join_deadline = p.get_double("join_deadline", 0.5, 0.0, 0.95);
    const auto kp = p.require_vector("kp", n, 0.0, 1e4);
    const auto kd = p.require_vector("kd", n, 0.0, 1e3);
    const auto tau_max = p.require_vector("tau_max", n, 0.0, 1e4);
    const auto report_every =
        static_cast<std::uint64_t>(p.get_int("report_every", 500, 1, 1'000'000'000));
    const auto names = split_names(p.get_string("joint_names", ""), n);
    const bool publish_terms = p.get_bool("publish_terms", true);
    // Readers of control_terms to wait for before going active (a recorder
    // that must not miss the first cycles); 0: none.
    const int terms_readers = static_cast<int>(p.get_int("expect_terms_readers", 0, 0, 64));
    auto state_in = node.reader<msg::JointState>(p.get_string("state_topic", "joint_state"),
                                                 runtime::qos::kControl);
    const std::string ref_topic = p.get_string("reference_topic", "reference");
    auto ref_in = node.reader<msg::ReferenceSample>(ref_topic, runtime::qos::kControl);
    // Fast DDS's write allocates; the control thread hands the command over.
    auto cmd_out = std::make_unique<runtime::AsyncWriter<msg::TorqueCommand>>(
        node.participant(), p.get_string("command_topic", "torque_command"), runtime::qos::kControl);
    auto report_out = std::make_unique<runtime::AsyncWriter<msg::TrackingReport, 4>>(
        node.participant(), p.get_string("tracking_topic", "tracking"), runtime::qos::kStatus);
    std::unique_ptr<runtime::AsyncWriter<msg::ControlTerms>> terms_out;
    if (publish_terms) {
      terms_out = std::make_unique<runtime::AsyncWriter<msg::ControlTerms>>(
          node.participant(), p.get_string("terms_topic", "control_terms"), runtime::qos::kControl);
    }
    std::unique_ptr<runtime::Reader<msg::ContactTorque>> cm_in;
    const std::string cm_topic = p.get_string("tau_cm_topic", "tau_cm");
    if (with_cm) cm_in = node.reader<msg::ContactTorque>(cm_topic, runtime::qos::kControl);
    std::unique_ptr<runtime::Reader<msg::JointTorques>> id_in;
    const std::string id_topic = p.get_string("tau_id_topic", "tau_id");
    if (with_id) id_in = node.reader<msg::JointTorques>(id_topic, runtime::qos::kControl);
    p.finish();
    runtime::PeerHealth health(node);
    const std::uint64_t stale = lockstep ? 0 : stale_cycles;
    const int h_ref = health.watch(ref_topic, stale);
    const int h_id = health.watch(id_topic, stale);
    // One watch per expert: with several experts on tau_cm the topic stays
    // live while one of them is dead, and its last torque must not be
    // used on as if fresh.
    std::array<int, kMaxExperts> h_cm{};
    for (std::size_t e = 0; e < n_experts; ++e) {
      h_cm[e] = health.watch_keyed(cm_topic, "expert_id", std::to_string(e), "0", stale);
    }
    const control::JointPd pd(kp, kd);
    control::TrackingStats stats(n);

    node.require(*state_in, 1, "reader");
    node.require(*ref_in, 1, "reader");
    node.require(*cmd_out, 1, "writer");
    if (with_id) node.require(*id_in, 1, "reader");
    if (terms_out && terms_readers > 0) node.require(*terms_out, terms_readers, "writer");
    if (with_cm) node.require(*cm_in, static_cast<int>(n_experts), "reader");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*state_in);
    wait.attach(*ref_in);
    wait.attach(*health.events());  // a producer's death wakes a waiting cycle
    if (with_id) wait.attach(*id_in);
    runtime::CycleBuffer<msg::JointTorques> ids;
    msg::JointTorques id_sample{};
    if (with_cm) wait.attach(*cm_in);
    std::array<runtime::CycleBuffer<msg::ContactTorque>, kMaxExperts> cms;
    msg::ContactTorque cm_sample{};
    runtime::PendingSample<msg::JointState> state;
    runtime::CycleBuffer<msg::ReferenceSample> refs;
    msg::ReferenceSample ref_in_sample{};
    msg::TorqueCommand cmd{};
    msg::TrackingReport report{};
    msg::ControlTerms terms{};
    terms.n_joints(static_cast<uint32_t>(n));
    cmd.n_joints(static_cast<uint32_t>(n));
    bool served_any = false;
    std::uint64_t last_served = 0;
    double last_served_time = 0.0;
    // Degraded service: the reference held, cycles counted, the status flag.
    runtime::HeldInput<msg::ReferenceSample> held_ref;
    runtime::DegradedServing serving(node);
    runtime::JoinDeadline join(join_deadline);
    constexpr std::int64_t kIdleWaitUs = 100'000;

    while (node.ok()) {
      if (!wait.wait(std::chrono::microseconds(join.timeout_us(monotonic_ns(), kIdleWaitUs)))) {
        node.tick();
        if (!join.started()) continue;  // else the join deadline passed: serve with what there is
      }
      health.update();
      while (ref_in->take(ref_in_sample)) {
        refs.store(ref_in_sample);
        health.saw(h_ref, ref_in_sample.cycle());
      }
      if (with_id) {
        while (id_in->take(id_sample)) {
          ids.store(id_sample);
          health.saw(h_id, id_sample.cycle());
        }
      }
      if (with_cm) {
        while (cm_in->take(cm_sample)) {
          if (cm_sample.expert_id() < n_experts) {
            cms[cm_sample.expert_id()].store(cm_sample);
            health.saw(h_cm[cm_sample.expert_id()], cm_sample.cycle());
          } else {
            node.count_rejected();  // an expert this optimizer was not told about
          }
        }
      }
      // A newer state arriving before the previous one was served: that
      // cycle got no command from us.
      node.count_missed(state.drain(*state_in));
      if (!state.pending()) continue;
      const msg::JointState& st = state.get();
      if (!lockstep) {
        join.start(st.cycle(), st.stamp_ns(), runtime::period_of_state(st.cycle(), st.sim_time()), monotonic_ns());
      }
      // This cycle's samples only, in lock-step or while the join wait lasts.
      const bool exact = lockstep || join.open(monotonic_ns());
      if (served_any && st.cycle() == last_served) {
        // The sim re-sent a state it is still waiting on: answer it again.
        cmd_out->write(cmd);
        state.clear();
        join.stop();
        continue;
      }
      // Each input: this cycle's sample; if there is none, wait for it while
      // its producers live, else serve without it (degraded).
      constexpr unsigned kNoRef = 1u, kNoId = 2u, kNoCm = 4u;
      unsigned degraded = 0;
      const std::uint64_t k = st.cycle();
      const msg::ReferenceSample* match = held_ref.pick(refs.match(k, exact), health.live(h_ref));
      if (match == nullptr) continue;  // wait for it
      if (held_ref.held()) {
        degraded |= kNoRef;  // its producer is dead: the last one is held
      } else if (!health.fresh(h_ref, k)) {
        degraded |= kNoRef;  // stale (real time): the newest is held
      }
      const msg::JointTorques* tau_id = with_id ? ids.match(k, exact) : nullptr;
      if (with_id && (tau_id == nullptr || !health.fresh(h_id, k))) {
        if (tau_id == nullptr && health.live(h_id)) continue;  // wait for it
        tau_id = nullptr;  // PD only (Calandra eq. 12 without tau_ID)
        degraded |= kNoId;
      }
      std::array<const msg::ContactTorque*, kMaxExperts> cm{};
      bool cm_missing = false;
      for (std::size_t e = 0; with_cm && e < n_experts; ++e) {
        cm[e] = cms[e].match(k, exact);
        if (cm[e] != nullptr && health.fresh(h_cm[e], k)) continue;
        if (cm[e] == nullptr && health.live(h_cm[e])) {
          cm_missing = true;
        } else {
          cm[e] = nullptr;  // PD+ID for this cycle
          degraded |= kNoCm;
        }
      }
      if (cm_missing) continue;  // wait for every expert of this cycle
      const msg::ReferenceSample& ref = *match;
      const auto t0 = monotonic_ns();
      state.clear();
      join.stop();
      if (st.n_joints() != n || ref.n_joints() != n ||
          !control::all_finite(st.position().data(), n) ||
          !control::all_finite(st.velocity().data(), n) ||
          !control::all_finite(ref.position().data(), n) ||
          !control::all_finite(ref.velocity().data(), n)) {
        node.count_rejected();
        continue;
      }
      bool late = ref.cycle() != st.cycle() && (degraded & kNoRef) == 0;
      late = late || (tau_id != nullptr && tau_id->cycle() != st.cycle());
      for (std::size_t e = 0; with_cm && e < n_experts; ++e) {
        late = late || (cm[e] != nullptr && cm[e]->cycle() != st.cycle());
      }
      if (late) node.count_late();
      double* tau = cmd.torque().data();
      double* tau_pd = terms.tau_pd().data();
      double* tau_id_term = terms.tau_id().data();
      double* tau_cm = terms.tau_cm().data();
      pd.compute(ref.position().data(), ref.velocity().data(), st.position().data(),
                 st.velocity().data(), tau_pd);
      std::fill(tau_id_term, tau_id_term + n, 0.0);
      std::fill(tau_cm, tau_cm + n, 0.0);
      if (tau_id != nullptr) {
        if (tau_id->n_joints() != n || !control::all_finite(tau_id->torque().data(), n)) {
          node.count_rejected();
          continue;
        }
        std::copy(tau_id->torque().data(), tau_id->torque().data() + n, tau_id_term);
      }
      bool cm_bad = false;
      std::uint32_t expert_mask = 0;
      for (std::size_t e = 0; with_cm && e < n_experts; ++e) {
        if (cm[e] == nullptr || cm[e]->active() == 0) continue;
        if (cm[e]->n_joints() != n || !control::all_finite(cm[e]->torque().data(), n)) {
          cm_bad = true;
          break;
        }
        for (std::size_t j = 0; j < n; ++j) tau_cm[j] += cm[e]->torque()[j];  // eqs. (6), (13)
        expert_mask |= 1u << e;
      }
      if (cm_bad) {
        node.count_rejected();
        continue;
      }
      bool clamped = false;
      for (std::size_t j = 0; j < n; ++j) {
        const double u = tau_pd[j] + tau_id_term[j] + tau_cm[j];  // eqs. (12), (13)
        tau[j] = std::clamp(u, -tau_max[j], tau_max[j]);
        clamped = clamped || tau[j] != u;
      }
      if (!control::all_finite(tau, n)) {  // cannot happen with finite inputs; never send it
        node.count_rejected();
        continue;
      }
      cmd.cycle(st.cycle());
      cmd.sim_time(st.sim_time());
      cmd.source_stamp_ns(st.stamp_ns());
      cmd.stamp_ns(monotonic_ns());
      cmd_out->write(cmd);
      if (terms_out) {
        terms.cycle(st.cycle());
        terms.sim_time(st.sim_time());
        std::copy_n(ref.position().data(), n, terms.q_des().data());
        std::copy_n(st.position().data(), n, terms.q().data());
        std::copy_n(ref.velocity().data(), n, terms.qd_des().data());
        std::copy_n(st.velocity().data(), n, terms.qd().data());
        std::copy_n(ref.acceleration().data(), n, terms.qdd_des().data());
        std::copy_n(tau, n, terms.u().data());
        terms.expert_mask(expert_mask);
        terms.flags((clamped ? 1u : 0u) | (degraded != 0 ? runtime::kCycleDegraded : 0u));
        terms.stamp_ns(monotonic_ns());
        terms_out->write(terms);
      }
      stats.add(ref.position().data(), st.position().data());
      if (st.cycle() % report_every == 0) {
        fill_report(stats, st.cycle(), st.sim_time(), report);
        report_out->write(report);
      }
      serving.note(degraded != 0);
      if ((degraded & kNoRef) == 0) held_ref.keep(ref);
      served_any = true;
      last_served = st.cycle();
      last_served_time = st.sim_time();
      const auto t1 = monotonic_ns();
      node.cycle_done(st.cycle(), st.sim_time(), t1 - t0, t1 - st.stamp_ns());
    }

    if (stats.samples() > 0) {
      fill_report(stats, last_served, last_served_time, report);
      report_out->write(report);
      report_out->flush(std::chrono::milliseconds(500));
      std::printf("wbo '%s': tracking error over %llu cycles (sim time %.3f s); %llu cycles degraded "
                  "in %llu episodes\n",
                  node.name().c_str(), static_cast<unsigned long long>(stats.samples()),
                  report.sim_time(), static_cast<unsigned long long>(serving.cycles()),
                  static_cast<unsigned long long>(serving.episodes()));
      std::printf("  %-16s %12s %12s %12s\n", "joint", "mean|e| deg", "rms deg", "max deg");
      for (std::size_t j = 0; j < n; ++j) {
        constexpr double kDeg = 180.0 / M_PI;
        std::printf("  %-16s %12.4f %12.4f %12.4f\n", names[j].c_str(), stats.mean_abs(j) * kDeg,
                    stats.rms(j) * kDeg, stats.max_abs(j) * kDeg);
      }
      std::fflush(stdout);
    }
  });
}
