#include "io/helper_json.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace skinfit {
namespace {

// Every parameter of the swing-twist helper and of the bulge's gain goes
// through JSON and back unchanged, the child named by joint name.
TEST(HelperJsonTest, SwingTwistAndBulgeGainsRoundTrip) {
  const Skeleton sk = testing::MakeChain(3);
  HelperBone st;
  st.type = HelperType::kSwingTwist;
  st.name = "st";
  st.joint = 1;
  st.driver = 2;
  st.swing_fraction = 0.75;
  st.alpha = 0.125;
  st.axis = Eigen::Vector3d(0, 0.6, 0.8);
  HelperBone bulge;
  bulge.type = HelperType::kBulge;
  bulge.name = "b";
  bulge.joint = 0;
  bulge.driver = 1;
  bulge.beta = 0.5;
  bulge.beta_linear = 0.25;
  bulge.beta_cubic = 0.0625;
  bulge.bend_limit = 1.5;
  bulge.offset = Eigen::Vector3d(0.5, 0.1, 0);
  for (const HelperBone& h : {st, bulge}) {
    const nlohmann::json j = HelperToJson(h, sk);
    HelperBone back;
    ASSERT_TRUE(HelperFromJson(j, sk, "helpers[0]", &back).ok()) << j.dump();
    EXPECT_EQ(back.type, h.type);
    EXPECT_EQ(back.driver, h.driver) << j.dump();
    EXPECT_EQ(back.swing_fraction, h.swing_fraction);
    EXPECT_EQ(back.alpha, h.alpha);
    EXPECT_EQ(back.beta, h.beta);
    EXPECT_EQ(back.beta_linear, h.beta_linear);
    EXPECT_EQ(back.beta_cubic, h.beta_cubic);
    EXPECT_EQ(back.bend_limit, h.bend_limit);
    EXPECT_LT((back.axis - h.axis).norm(), 1e-15);
  }
  // Without twist_from the twist is the joint's own; a twist_from that is not
  // a child of the joint is refused, naming the helper.
  HelperBone own;
  ASSERT_TRUE(HelperFromJson({{"type", "swing_twist"}, {"joint", "j1"}}, sk, "helpers[1]", &own).ok());
  EXPECT_EQ(own.driver, -1);
  EXPECT_EQ(own.swing_fraction, 1.0);
  const Status bad = HelperFromJson({{"type", "swing_twist"}, {"joint", "j1"}, {"twist_from", "j0"}}, sk, "helpers[2]", &own);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("helpers[2]"), std::string::npos) << bad.message();
}

}  // namespace
}  // namespace skinfit
