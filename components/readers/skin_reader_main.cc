/// skinwbc_skin_reader: raw tactile frames -> cleaned activations.
///
/// Reads:  skin_raw (SkinFrame) — taxels 0..255 of one patch, every cycle
/// Writes: skin (SkinActivation) — activations in [0, 1] and a patch summary,
///         with the raw frame's cycle and sim time
///
/// The algorithm is sensors::SkinFilter (baseline from calibration frames,
/// drift tracking outside contact, persistence against taxels that fire with
/// no contact). A frame of the wrong length or for another patch is rejected
/// and counted, never passed on; while calibrating nothing is published.
#include <algorithm>

#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/node.h"
#include "components/sensors/skin_filter.h"

using namespace skinwbc;
using runtime::monotonic_ns;

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "skin_reader", [](runtime::Node& node) {
    auto& p = node.params();
    const auto n = static_cast<std::size_t>(p.get_int("n_taxels", 384, 1, msg::kMaxTaxels));
    const auto patch = static_cast<std::uint32_t>(p.get_int("patch_id", 0, 0, 1 << 20));
    sensors::SkinFilterParams fp;
    fp.calibration_frames = static_cast<int>(p.get_int("calibration_frames", fp.calibration_frames, 1, 100000));
    fp.baseline_time_constant_s = p.get_double("baseline_time_constant", fp.baseline_time_constant_s, 1e-3, 1e5);
    fp.contact_threshold = p.get_double("contact_threshold", fp.contact_threshold, 0.0, 255.0);
    fp.min_persistence = static_cast<int>(p.get_int("min_persistence", fp.min_persistence, 1, 10000));
    fp.deadband = p.get_double("deadband", fp.deadband, 0.0, 255.0);
    fp.full_scale = p.get_double("full_scale", fp.full_scale, 1.0, 255.0);
    const double dt = p.get_double("dt", 0.001, 1e-5, 1.0);  // the sim's cycle
    auto raw_in = node.reader<msg::SkinFrame>(p.get_string("raw_topic", "skin_raw"),
                                              runtime::qos::kControl);
    auto out = std::make_unique<runtime::AsyncWriter<msg::SkinActivation>>(
        node.participant(), p.get_string("skin_topic", "skin"), runtime::qos::kControl);
    // Readers of the output to wait for before going active: in lock-step
    // every consumer must have matched before cycle 0's sample goes out.
    const int expect_readers = static_cast<int>(p.get_int("expect_readers", 1, 1, 64));
    p.finish();
    try {
      fp.validate();  // combinations, e.g. full_scale > deadband
    } catch (const std::invalid_argument& e) {
      p.reject_component(e.what());
    }
    sensors::SkinFilter filter(n, fp);

    node.require(*raw_in, 1, "reader");
    node.require(*out, expect_readers, "writer");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*raw_in);
    msg::SkinFrame raw{};
    msg::SkinActivation act{};
    act.patch_id(patch);
    bool served_any = false;
    while (node.ok()) {
      if (!wait.wait(std::chrono::milliseconds(100))) {
        node.tick();
        continue;
      }
      while (raw_in->take(raw)) {
        const auto t0 = monotonic_ns();
        if (raw.patch_id() != patch) {
          node.count_rejected();
          continue;
        }
        if (served_any && raw.cycle() == act.cycle()) {
          // The sim re-sent a cycle it is still waiting on (lock-step): a
          // consumer may have missed our answer. Answer again, unfiltered:
          // the same frame must not move the baseline twice.
          out->write(act);
          continue;
        }
        const auto verdict = filter.update(raw.taxels().data(), raw.n_taxels(), dt);
        if (sensors::is_rejection(verdict)) {
          node.count_rejected();
          continue;
        }
        // While calibrating the activations are 0 and flagged so: in
        // lock-step every cycle needs its sample downstream.
        const bool calibrating = verdict == sensors::SkinVerdict::kCalibrating;
        act.flags(calibrating ? msg::kSkinCalibrating : 0u);
        const auto& a = filter.activations();
        std::transform(a.begin(), a.end(), act.activation().begin(),
                       [](double v) { return static_cast<float>(v); });
        const auto& s = filter.summary();
        act.cycle(raw.cycle());
        act.sim_time(raw.sim_time());
        act.sum(s.sum);
        act.max(s.max);
        act.n_taxels(static_cast<std::uint32_t>(n));
        act.active(static_cast<std::uint32_t>(s.active));
        act.max_taxel(s.max_taxel);
        act.stamp_ns(monotonic_ns());
        out->write(act);
        served_any = true;
        const auto t1 = monotonic_ns();
        node.cycle_done(raw.cycle(), raw.sim_time(), t1 - t0, t1 - raw.stamp_ns());
      }
    }
  });
}
