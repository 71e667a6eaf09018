// The skin and F/T reader processes on real DDS, fed by the test process:
// calibration/tare, cleaned output with the input's cycle, and bad frames
// (wrong length, NaN wrench) rejected, counted and never passed on.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/integration/harness.h"

using namespace skinwbc;
using Ms = std::chrono::milliseconds;

namespace {

constexpr int kTaxels = 384;

template <typename T>
bool wait_take(runtime::Reader<T>& r, T& out, std::chrono::milliseconds timeout) {
  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(r);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!r.take(out)) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    wait.wait(Ms(20));
  }
  return true;
}

class Readers : public ::testing::Test {
 protected:
  void SetUp() override {
    graph_ = dir_.write("readers.xml", R"(<graph name="readers_test">
  <!-- The test writes skin_raw and ft_raw (and, alone with the gating, skin and ft). -->
  <component name="skin_reader" executable="skinwbc_skin_reader">
    <input topic="skin_raw" type="SkinFrame" optional="true"/>
    <output topic="skin" type="SkinActivation"/>
    <param name="calibration_frames" value="5"/>
    <param name="min_persistence" value="3"/>
    <param name="status_period" value="0.01"/>
  </component>
  <component name="gating" executable="skinwbc_gating_classifier">
    <input topic="skin" type="SkinActivation"/>
    <input topic="ft" type="Wrench"/>
    <output topic="experts" type="ExpertActivation"/>
    <param name="mode" value="threshold"/>
    <param name="n_regions" value="4"/>
    <param name="n_experts" value="2"/>
    <param name="expert_region" value="1 3"/>
    <param name="on_threshold" value="2 2"/>
    <param name="off_threshold" value="1 1"/>
    <param name="min_on_frames" value="3"/>
    <param name="min_off_frames" value="2"/>
    <param name="status_period" value="0.01"/>
  </component>
  <component name="ft_reader" executable="skinwbc_ft_reader">
    <input topic="ft_raw" type="Wrench" optional="true"/>
    <output topic="ft" type="Wrench"/>
    <param name="tare_samples" value="5"/>
    <param name="cutoff" value="50"/>
    <param name="status_period" value="0.01"/>
  </component>
</graph>)");
  }
  test::TempDir dir_;
  std::string graph_;
};

TEST_F(Readers, SkinReaderCalibratesCleansAndRejectsWrongLength) {
  test::GraphFixture fx(graph_, 38, {"skin_reader"});
  runtime::Writer<msg::SkinFrame> raw(fx.participant(), "skin_raw", runtime::qos::kControl);
  runtime::Reader<msg::SkinActivation> out(fx.participant(), "skin", runtime::qos::kControl);
  ASSERT_TRUE(raw.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(out.wait_matched(1, std::chrono::seconds(30)));
  fx.runner().wait_active(std::chrono::seconds(60));

  msg::SkinFrame f{};
  f.n_taxels(kTaxels);
  for (int i = 0; i < kTaxels; ++i) f.taxels()[i] = static_cast<std::uint8_t>(10 + i % 7);
  std::uint64_t cycle = 0;
  auto send = [&] {
    f.cycle(cycle);
    f.sim_time(0.001 * static_cast<double>(cycle));
    raw.write(f);
    ++cycle;
  };
  // Calibration: each frame comes out flagged, with no activation, so a
  // lock-step graph still gets one sample per cycle.
  msg::SkinActivation a{};
  for (std::uint64_t k = 0; k < 5; ++k) {
    send();
    ASSERT_TRUE(wait_take(out, a, Ms(10000)));
    EXPECT_EQ(a.cycle(), k);
    EXPECT_EQ(a.flags() & msg::kSkinCalibrating, msg::kSkinCalibrating) << "frame " << k;
    EXPECT_EQ(a.active(), 0u);
    EXPECT_EQ(a.sum(), 0.0);
  }
  send();  // cycle 5: the first cleaned frame, all at baseline
  ASSERT_TRUE(wait_take(out, a, Ms(10000)));
  EXPECT_EQ(a.cycle(), 5u);
  EXPECT_EQ(a.flags(), 0u);
  EXPECT_EQ(a.n_taxels(), static_cast<std::uint32_t>(kTaxels));
  EXPECT_EQ(a.active(), 0u);

  // A frame of the wrong length is rejected, not passed on.
  f.n_taxels(kTaxels - 1);
  send();  // cycle 6
  f.n_taxels(kTaxels);

  // A press on taxels 100..109 (+120 counts) counts after 3 frames.
  for (int i = 100; i < 110; ++i) f.taxels()[i] = static_cast<std::uint8_t>(f.taxels()[i] + 120);
  for (int k = 0; k < 4; ++k) {
    send();  // cycles 7..10
    ASSERT_TRUE(wait_take(out, a, Ms(10000)));
    EXPECT_EQ(a.cycle(), 7u + static_cast<std::uint64_t>(k)) << "cycle 6 must not come out";
    if (k < 2) {
      EXPECT_EQ(a.active(), 0u) << "before min_persistence, frame " << k;
    }
  }
  EXPECT_EQ(a.active(), 10u);
  EXPECT_GT(a.activation()[105], 0.5f);
  EXPECT_EQ(a.activation()[200], 0.0f);
  EXPECT_GE(a.max_taxel(), 100);
  EXPECT_LT(a.max_taxel(), 110);

  std::string why;
  ASSERT_TRUE(fx.runner().wait_until(
      [](const launcher::StatusMap& st) {
        auto it = st.find("skin_reader");
        return it != st.end() && it->second.rejected_inputs() == 1;
      },
      std::chrono::seconds(10), &why))
      << why;
}

TEST_F(Readers, FtReaderTaresFiltersAndRejectsNaN) {
  test::GraphFixture fx(graph_, 39, {"ft_reader"});
  runtime::Writer<msg::Wrench> raw(fx.participant(), "ft_raw", runtime::qos::kControl);
  runtime::Reader<msg::Wrench> out(fx.participant(), "ft", runtime::qos::kControl);
  ASSERT_TRUE(raw.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(out.wait_matched(1, std::chrono::seconds(30)));
  fx.runner().wait_active(std::chrono::seconds(60));

  const double bias[6] = {1.0, -2.0, 3.0, 0.1, -0.2, 0.3};
  msg::Wrench w{};
  std::uint64_t cycle = 0;
  auto send = [&](double fz) {
    for (int i = 0; i < 3; ++i) {
      w.force()[i] = bias[i] + (i == 2 ? fz : 0.0);
      w.torque()[i] = bias[i + 3];
    }
    w.cycle(cycle++);
    raw.write(w);
  };
  // Tare: each sample comes out flagged and zero (one per cycle for a
  // lock-step graph).
  msg::Wrench y{};
  for (std::uint64_t k = 0; k < 5; ++k) {
    send(0.0);
    ASSERT_TRUE(wait_take(out, y, Ms(10000)));
    EXPECT_EQ(y.cycle(), k);
    EXPECT_EQ(y.flags() & msg::kWrenchTaring, msg::kWrenchTaring) << "sample " << k;
    EXPECT_EQ(y.force()[2], 0.0);
  }
  send(0.0);
  ASSERT_TRUE(wait_take(out, y, Ms(10000)));
  EXPECT_EQ(y.cycle(), 5u);
  EXPECT_EQ(y.flags(), 0u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(y.force()[i], 0.0, 1e-12);
    EXPECT_NEAR(y.torque()[i], 0.0, 1e-12);
  }

  // A NaN sample is rejected and does not disturb the filter.
  w.force()[0] = std::numeric_limits<double>::quiet_NaN();
  w.cycle(cycle++);
  raw.write(w);  // cycle 6
  // A 5 N step on fz: the low-pass (50 Hz at 1 kHz) rises to it.
  for (int k = 0; k < 200; ++k) {
    send(5.0);
    ASSERT_TRUE(wait_take(out, y, Ms(10000)));
    ASSERT_NE(y.cycle(), 6u);
    ASSERT_TRUE(std::isfinite(y.force()[0]));
  }
  EXPECT_NEAR(y.force()[2], 5.0, 1e-3);
  EXPECT_NEAR(y.force()[0], 0.0, 1e-9);

  std::string why;
  ASSERT_TRUE(fx.runner().wait_until(
      [](const launcher::StatusMap& st) {
        auto it = st.find("ft_reader");
        return it != st.end() && it->second.rejected_inputs() == 1;
      },
      std::chrono::seconds(10), &why))
      << why;
}

TEST_F(Readers, GatingJoinsSkinAndWrenchByCycleAndSwitchesWithHysteresis) {
  test::GraphFixture fx(graph_, 40, {"gating"});
  runtime::Writer<msg::SkinActivation> skin(fx.participant(), "skin", runtime::qos::kControl);
  runtime::Writer<msg::Wrench> ft(fx.participant(), "ft", runtime::qos::kControl);
  runtime::Reader<msg::ExpertActivation> out(fx.participant(), "experts", runtime::qos::kControl);
  ASSERT_TRUE(skin.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(ft.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(out.wait_matched(1, std::chrono::seconds(30)));
  fx.runner().wait_active(std::chrono::seconds(60));

  msg::SkinActivation s{};
  msg::Wrench w{};
  msg::ExpertActivation e{};
  s.n_taxels(kTaxels);
  // Region 1 is taxels 96..191 (4 equal bands of 384).
  auto step = [&](std::uint64_t k, float press) {
    for (int i = 96; i < 106; ++i) s.activation()[i] = press;
    s.cycle(k);
    w.cycle(k);
    skin.write(s);  // the skin comes first: the gating waits for the wrench
    ft.write(w);
    EXPECT_TRUE(wait_take(out, e, Ms(10000))) << "cycle " << k;
    EXPECT_EQ(e.cycle(), k);
    EXPECT_EQ(e.n_experts(), 2u);
    return e.mask();
  };
  EXPECT_EQ(step(0, 0.0f), 0u);
  EXPECT_EQ(step(1, 0.5f), 0u);  // sum 5 > 2: on-run 1
  EXPECT_EQ(step(2, 0.5f), 0u);  // on-run 2
  EXPECT_EQ(step(3, 0.5f), 1u);  // on-run 3: expert 0 (region 1) on
  EXPECT_EQ(step(4, 0.15f), 1u); // sum 1.5 in [off, on]: holds
  EXPECT_EQ(step(5, 0.0f), 1u);  // off-run 1
  EXPECT_EQ(step(6, 0.0f), 0u);  // off-run 2: off

  // Wrong length: rejected, counted, no output for that cycle.
  s.n_taxels(kTaxels - 4);
  s.cycle(7);
  skin.write(s);
  s.n_taxels(kTaxels);
  EXPECT_EQ(step(8, 0.0f), 0u);
  std::string why;
  ASSERT_TRUE(fx.runner().wait_until(
      [](const launcher::StatusMap& st) {
        auto it = st.find("gating");
        return it != st.end() && it->second.rejected_inputs() == 1;
      },
      std::chrono::seconds(10), &why))
      << why;
}

}  // namespace
