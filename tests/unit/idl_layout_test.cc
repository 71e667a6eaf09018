// fastddsgen 2.3.0 can declare a padded struct "plain"; data sharing then
// copies sizeof(T) bytes as if they were the CDR image. Guard every type we
// share: no padding (sizeof == max CDR size) and declared plain and bounded.
#include <gtest/gtest.h>

#include "components/runtime/types.h"

using namespace skinwbc;

template <typename T>
class IdlLayout : public ::testing::Test {};

using AllTypes = ::testing::Types<msg::JointState, msg::TorqueCommand, msg::ReferenceSample,
                                  msg::SkinFrame, msg::Wrench, msg::ComponentStatus,
                                  msg::TrackingReport, msg::SkinActivation,
                                  msg::ExpertActivation, msg::ContactTorque,
                                  msg::JointTorques, msg::ControlTerms, msg::ContactTruth,
                                  msg::HumanoidTruth, msg::FootWrenches, msg::PushCommand,
                                  msg::DynamicsTerms, msg::BalanceCommand, msg::ContactForces,
                                  msg::SwapCommand, msg::GraphEvent, msg::GraphCommand>;
TYPED_TEST_SUITE(IdlLayout, AllTypes);

TYPED_TEST(IdlLayout, SizeofEqualsMaxCdrSize) {
  EXPECT_EQ(sizeof(TypeParam), TypeParam::getMaxCdrSerializedSize());
}

TYPED_TEST(IdlLayout, PlainAndBounded) {
  typename runtime::MsgTraits<TypeParam>::PubSubType t;
  EXPECT_TRUE(t.is_plain());
  EXPECT_TRUE(t.is_bounded());
}

TYPED_TEST(IdlLayout, CdrRoundTripPreservesEveryByte) {
  TypeParam a{};
  auto* bytes = reinterpret_cast<unsigned char*>(&a);
  for (std::size_t i = 0; i < sizeof(a); ++i) bytes[i] = static_cast<unsigned char>(i * 7 + 3);
  typename runtime::MsgTraits<TypeParam>::PubSubType t;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(t.m_typeSize);
  ASSERT_TRUE(t.serialize(&a, &payload));
  TypeParam b{};
  ASSERT_TRUE(t.deserialize(&payload, &b));
  EXPECT_EQ(std::memcmp(&a, &b, sizeof(a)), 0);
}

TEST(IdlBounds, FitTheRobots) {
  EXPECT_GE(msg::kMaxJoints, 34u);   // Atlas with free base, like Yamane's Sarcos
  EXPECT_GE(msg::kMaxTaxels, 384u);  // iCub forearm skin
}
