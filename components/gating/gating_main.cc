/// skinwbc_gating_classifier: which contact experts are active, cycle by cycle.
///
/// Reads:  skin (SkinActivation), ft (Wrench) — joined by cycle
/// Writes: experts (ExpertActivation) — bit j set when expert j is active,
///         with the skin sample's cycle and sim time
///
/// The gating network of Calandra eq. (6), J = g(q, s, F): features are the
/// per-region sum and max of the cleaned skin (taxel i belongs to region
/// ⌊i R / N⌋, i.e. R equal bands of the patch) and |F|, |T|. `mode` picks
/// the implementation, swappable between runs:
///   threshold — expert j watches region expert_region[j]: on after
///               min_on_frames frames with its activation sum above
///               on_threshold[j], off after min_off_frames below
///               off_threshold[j];
///   svm       — a classifier trained with libsvm,
///               loaded from `model` (a file written by SvmGating::save),
///               which must have 2R + 2 features.
/// In `sync = lockstep` a skin sample waits for the wrench of its cycle;
/// in `sync = latest` it uses the newest wrench up to its cycle.
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "components/gating/gating.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/node.h"
#include "components/runtime/swap.h"

using namespace skinwbc;
using runtime::monotonic_ns;

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "gating_classifier", [](runtime::Node& node) {
    auto& p = node.params();
    const bool svm = p.get_choice("mode", "threshold", {"threshold", "svm"}) == "svm";
    const bool lockstep = p.get_choice("sync", "lockstep", {"lockstep", "latest"}) == "lockstep";
    const auto n_taxels = static_cast<std::size_t>(p.get_int("n_taxels", 384, 1, msg::kMaxTaxels));
    const int n_regions = static_cast<int>(p.get_int("n_regions", 4, 1, 64));
    gating::GatingFeaturesConfig fc;
    fc.num_regions = n_regions;
    fc.region_of_taxel.resize(n_taxels);
    for (std::size_t i = 0; i < n_taxels; ++i) {
      fc.region_of_taxel[i] = static_cast<int>(i * static_cast<std::size_t>(n_regions) / n_taxels);
    }
    gating::GatingFeatures features(fc);

    std::unique_ptr<gating::GatingClassifier> classifier;
    if (svm) {
      const std::string model = p.get_string("model", "");
      if (model.empty()) p.reject_component("mode 'svm' needs parameter 'model' (a gating model file)");
      try {
        classifier = std::make_unique<gating::SvmGating>(gating::SvmGating::load(model, features.size()));
      } catch (const std::runtime_error& e) {
        p.reject("model", std::string("a gating model file with ") + std::to_string(features.size()) +
                              " features (" + e.what() + ")");
      }
    } else {
      const auto n_experts = static_cast<std::size_t>(p.get_int("n_experts", 1, 1, 32));
      const auto regions = p.get_vector("expert_region", std::vector<double>(n_experts, 0.0), n_experts,
                                        0, n_regions - 1);
      const auto on = p.get_vector("on_threshold", std::vector<double>(n_experts, 2.0), n_experts, 0, 1e6);
      const auto off = p.get_vector("off_threshold", std::vector<double>(n_experts, 1.0), n_experts, 0, 1e6);
      const int min_on = static_cast<int>(p.get_int("min_on_frames", 20, 1, 100000));
      const int min_off = static_cast<int>(p.get_int("min_off_frames", 50, 1, 100000));
      gating::ThresholdGatingConfig tc;
      tc.num_features = features.size();
      for (std::size_t j = 0; j < n_experts; ++j) {
        if (!(regions[j] == std::floor(regions[j]))) p.reject("expert_region", "region indices (integers)");
        if (off[j] > on[j]) p.reject("off_threshold", "values <= on_threshold, expert by expert");
        gating::ExpertThreshold e;
        e.feature_indices = {features.sum_index(static_cast<int>(regions[j]))};
        e.on_threshold = on[j];
        e.off_threshold = off[j];
        e.min_on_frames = min_on;
        e.min_off_frames = min_off;
        tc.experts.push_back(e);
      }
      classifier = std::make_unique<gating::ThresholdGating>(tc);
    }
    auto skin_in = node.reader<msg::SkinActivation>(p.get_string("skin_topic", "skin"), runtime::qos::kControl);
    auto ft_in = node.reader<msg::Wrench>(p.get_string("ft_topic", "ft"), runtime::qos::kControl);
    const int expect_readers = static_cast<int>(p.get_int("expect_readers", 1, 0, 64));
    auto out = std::make_unique<runtime::SlotOutput<msg::ExpertActivation>>(node, p.get_string("experts_topic", "experts"));
    p.finish();

    node.require(*skin_in, 1, "reader");
    node.require(*ft_in, 1, "reader");
    node.require(*out, expect_readers, "writer");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*skin_in);
    wait.attach(*ft_in);
    runtime::CycleBuffer<msg::Wrench, 64> wrenches;
    // Skin samples waiting for their wrench, oldest first: every cycle is
    // classified, in order, even when this process falls behind the sim.
    constexpr std::size_t kQueue = 64;
    std::array<msg::SkinActivation, kQueue> queue{};
    std::size_t head = 0, queued = 0;
    std::uint64_t newest_wrench = 0;
    bool any_wrench = false;
    msg::Wrench w{};
    msg::SkinActivation s{};
    msg::ExpertActivation ea{};
    ea.n_experts(static_cast<std::uint32_t>(classifier->num_experts()));
    std::vector<double> act(n_taxels, 0.0);
    bool served_any = false;
    while (node.ok()) {
      if (!wait.wait(std::chrono::milliseconds(100))) {
        node.tick();
        continue;
      }
      while (ft_in->take(w)) {
        wrenches.store(w);
        newest_wrench = any_wrench ? std::max(newest_wrench, w.cycle()) : w.cycle();
        any_wrench = true;
      }
      while (skin_in->take(s)) {
        if (s.n_taxels() != n_taxels) {
          node.count_rejected();
          continue;
        }
        if (served_any && s.cycle() == ea.cycle()) {
          // Re-sent upstream (lock-step): answer again; classifying the
          // same sample twice would advance the debouncing.
          out->write(ea);
          continue;
        }
        if (queued > 0 && queue[(head + queued - 1) % kQueue].cycle() == s.cycle()) continue;  // re-sent, queued
        if (queued == kQueue) {  // 64 cycles behind: the oldest is given up
          head = (head + 1) % kQueue;
          --queued;
          node.count_missed();
        }
        queue[(head + queued) % kQueue] = s;
        ++queued;
      }
      while (queued > 0) {
        const msg::SkinActivation& sk = queue[head];
        const msg::Wrench* wr = wrenches.match(sk.cycle(), lockstep);
        if (wr == nullptr) {
          // Its wrench may still come, unless newer ones already did.
          if (!any_wrench || newest_wrench <= sk.cycle()) break;
          node.count_missed();
          head = (head + 1) % kQueue;
          --queued;
          continue;
        }
        const auto t0 = monotonic_ns();
        for (std::size_t i = 0; i < n_taxels; ++i) act[i] = sk.activation()[i];
        const double f[3] = {wr->force()[0], wr->force()[1], wr->force()[2]};
        const double t[3] = {wr->torque()[0], wr->torque()[1], wr->torque()[2]};
        const double* x = nullptr;
        bool bad = false;
        try {
          x = features.compute(act.data(), n_taxels, f, t);
        } catch (const std::invalid_argument&) {  // NaN or wrong size: never passed on
          node.count_rejected();
          bad = true;
        }
        if (!bad) {
          // Skin still calibrating or F/T still taring: nothing to go on
          // yet, so no expert (and the classifier's debouncing does not start).
          const bool warming = (sk.flags() & msg::kSkinCalibrating) != 0 ||
                               (wr->flags() & msg::kWrenchTaring) != 0;
          ea.mask(warming ? 0u : classifier->classify(x, features.size()));
          ea.cycle(sk.cycle());
          ea.sim_time(sk.sim_time());
          ea.stamp_ns(monotonic_ns());
          out->write(ea);
          served_any = true;
          const auto t1 = monotonic_ns();
          node.cycle_done(sk.cycle(), sk.sim_time(), t1 - t0, t1 - sk.stamp_ns());
        }
        head = (head + 1) % kQueue;
        --queued;
      }
    }
  });
}
