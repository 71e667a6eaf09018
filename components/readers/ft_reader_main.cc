/// skinwbc_ft_reader: raw 6-axis F/T samples -> tared, filtered wrench.
///
/// Reads:  ft_raw (Wrench) — the sensor's raw reading, every cycle
/// Writes: ft (Wrench) — bias removed (tare over the first samples at
///         start-up) and low-passed (2nd-order Butterworth), with the raw
///         sample's cycle and sim time
///
/// The algorithm is sensors::FtFilter. A NaN/Inf or implausible sample is
/// rejected and counted, never passed on, and does not disturb the filter;
/// nothing is published while taring.
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/node.h"
#include "components/sensors/ft_filter.h"

using namespace skinwbc;
using runtime::monotonic_ns;

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "ft_reader", [](runtime::Node& node) {
    auto& p = node.params();
    sensors::FtFilterParams fp;
    fp.sample_rate_hz = p.get_double("sample_rate", fp.sample_rate_hz, 1.0, 1e5);
    fp.cutoff_hz = p.get_double("cutoff", fp.cutoff_hz, 0.01, 5e4);
    fp.tare_samples = static_cast<int>(p.get_int("tare_samples", fp.tare_samples, 1, 1000000));
    fp.f_max = p.get_double("f_max", fp.f_max, 1e-3, 1e6);
    fp.t_max = p.get_double("t_max", fp.t_max, 1e-3, 1e6);
    const auto sensor = static_cast<std::uint32_t>(p.get_int("sensor_id", 0, 0, 1 << 20));
    auto raw_in = node.reader<msg::Wrench>(p.get_string("raw_topic", "ft_raw"), runtime::qos::kControl);
    auto out = std::make_unique<runtime::AsyncWriter<msg::Wrench>>(
        node.participant(), p.get_string("ft_topic", "ft"), runtime::qos::kControl);
    // Readers of the output to wait for before going active: in lock-step
    // every consumer must have matched before cycle 0's sample goes out.
    const int expect_readers = static_cast<int>(p.get_int("expect_readers", 1, 1, 64));
    p.finish();
    try {
      fp.validate();  // combinations, e.g. cutoff below sample_rate / 2
    } catch (const std::invalid_argument& e) {
      p.reject_component(e.what());
    }
    sensors::FtFilter filter(fp);

    node.require(*raw_in, 1, "reader");
    node.require(*out, expect_readers, "writer");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*raw_in);
    msg::Wrench raw{}, w{};
    w.sensor_id(sensor);
    sensors::Wrench in{};
    bool served_any = false;
    while (node.ok()) {
      if (!wait.wait(std::chrono::milliseconds(100))) {
        node.tick();
        continue;
      }
      while (raw_in->take(raw)) {
        const auto t0 = monotonic_ns();
        if (raw.sensor_id() != sensor) {
          node.count_rejected();
          continue;
        }
        if (served_any && raw.cycle() == w.cycle()) {
          // A re-sent cycle (lock-step): answer again, without filtering
          // the same sample twice.
          out->write(w);
          continue;
        }
        for (int i = 0; i < 3; ++i) {
          in[i] = raw.force()[i];
          in[i + 3] = raw.torque()[i];
        }
        const auto verdict = filter.update(in);
        if (sensors::is_rejection(verdict)) {
          node.count_rejected();
          continue;
        }
        // While taring the output is 0 and flagged so: in lock-step every
        // cycle needs its sample downstream.
        w.flags(verdict == sensors::FtVerdict::kTaring ? msg::kWrenchTaring : 0u);
        const auto& y = filter.wrench();
        for (int i = 0; i < 3; ++i) {
          w.force()[i] = y[i];
          w.torque()[i] = y[i + 3];
        }
        w.cycle(raw.cycle());
        w.sim_time(raw.sim_time());
        w.stamp_ns(monotonic_ns());
        out->write(w);
        served_any = true;
        const auto t1 = monotonic_ns();
        node.cycle_done(raw.cycle(), raw.sim_time(), t1 - t0, t1 - raw.stamp_ns());
      }
    }
  });
}
