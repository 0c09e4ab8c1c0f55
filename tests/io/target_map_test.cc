#include "io/target_map.h"

#include <gtest/gtest.h>

namespace skinfit {
namespace {

// Rig vertices 0 and 2 are seam duplicates (one rest position); the target
// topology welds them and lists its vertices in another order.
TEST(TargetMapTest, SeamDuplicatesShareTheirWeldedVertex) {
  Eigen::Matrix3Xd rig(3, 4), target_rest(3, 3);
  rig << 0, 1, 0, 2,  //
      0, 0, 0, 0,     //
      0, 0, 0, 1;
  target_rest << 2, 0, 1,  //
      0, 0, 0,             //
      1, 0, 0;
  TargetMap map;
  ASSERT_TRUE(MakeTargetMap(rig, target_rest, 1e-6, "rest.obj", &map).ok());
  EXPECT_EQ(map.rig_to_target, (std::vector<int>{1, 2, 1, 0}));
  Eigen::Matrix3Xd posed = target_rest, out;
  posed.row(1).array() += 3;
  ASSERT_TRUE(map.Apply(posed, "t.obj", &out).ok());
  EXPECT_EQ(out.col(0), posed.col(1));
  EXPECT_EQ(out.col(2), posed.col(1));
  EXPECT_EQ(out.col(3), posed.col(0));
  // A target of another size.
  Status s = map.Apply(Eigen::Matrix3Xd::Zero(3, 5), "t.obj", &out);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("t.obj: has 5 vertices, the target rest mesh has 3"), std::string::npos) << s.message();
}

TEST(TargetMapTest, UnmatchedAndAmbiguousVerticesAreErrors) {
  Eigen::Matrix3Xd rig(3, 2), target_rest(3, 2);
  rig << 0, 1, 0, 0, 0, 0;
  target_rest << 0, 1.5, 0, 0, 0, 0;
  TargetMap map;
  Status s = MakeTargetMap(rig, target_rest, 1e-6, "rest.obj", &map);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("rest.obj: 1 of the rig's 2 rest vertices have no vertex within"), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("vertex 1 at (1, 0, 0), the nearest 0.5"), std::string::npos) << s.message();
  // Two target vertices at one rest position that move apart: ambiguous.
  target_rest << 0, 0, 0, 0, 0, 0;
  rig << 0, 0, 0, 0, 0, 0;
  ASSERT_TRUE(MakeTargetMap(rig, target_rest, 1e-6, "rest.obj", &map).ok());
  Eigen::Matrix3Xd posed(3, 2), out;
  posed << 0, 0.1, 0, 0, 0, 0;
  s = map.Apply(posed, "t.obj", &out);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("t.obj: vertices 0 and 1 share a rest position but are 0.1"), std::string::npos)
      << s.message();
  posed.setZero();
  EXPECT_TRUE(map.Apply(posed, "t.obj", &out).ok());  // together: fine
}

}  // namespace
}  // namespace skinfit
