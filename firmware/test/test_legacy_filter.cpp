// The legacy mode's filter, with the thesis's defects checked for explicitly.
#include <gtest/gtest.h>

#include <cmath>

#include "legacy_filter.h"

using namespace legacy;

static void expect_quat(const Quat& q, float w, float x, float y, float z, float tol = 1e-5f) {
  EXPECT_NEAR(q.w, w, tol);
  EXPECT_NEAR(q.x, x, tol);
  EXPECT_NEAR(q.y, y, tol);
  EXPECT_NEAR(q.z, z, tol);
}

TEST(LegacyFilter, HamiltonProduct) {
  Quat i{0, 1, 0, 0}, j{0, 0, 1, 0}, k{0, 0, 0, 1};
  expect_quat(mul(i, j), 0, 0, 0, 1);
  expect_quat(mul(j, k), 0, 1, 0, 0);
  expect_quat(mul(k, i), 0, 0, 1, 0);
  expect_quat(mul(j, i), 0, 0, 0, -1);
  // the thesis's z term used a.z*b.z: with a = w-only and b = z-only it gives 0 instead of 1
  expect_quat(mul(Quat{1, 0, 0, 0}, k), 0, 0, 0, 1);
  Quat a{0.5f, 0.5f, -0.5f, 0.5f}, b{0.1f, 0.7f, 0.1f, -0.7f};
  Quat ab = mul(a, b);
  EXPECT_NEAR(ab.w, 0.5f * 0.1f - 0.5f * 0.7f + 0.5f * 0.1f + 0.5f * 0.7f, 1e-6f);
  EXPECT_NEAR(ab.z, 0.5f * -0.7f + 0.5f * 0.1f + 0.5f * 0.7f + 0.5f * 0.1f, 1e-6f);
}

TEST(LegacyFilter, RotateSensorToWorld) {
  float h = std::sqrt(0.5f);
  Quat yaw90{h, 0, 0, h};  // +90 deg about z
  Vec3 v = rotate(yaw90, Vec3{1, 0, 0});
  EXPECT_NEAR(v.x, 0, 1e-6f);
  EXPECT_NEAR(v.y, 1, 1e-6f);
  Vec3 back = rotate_back(yaw90, v);
  EXPECT_NEAR(back.x, 1, 1e-6f);
  EXPECT_NEAR(back.y, 0, 1e-6f);
}

TEST(LegacyFilter, AccelCalibrationMovesTowardsOneG) {
  Vec3 off = accel_offset(Vec3{10, -5, 990}, 1000.0f);
  EXPECT_FLOAT_EQ(off.x, 10);
  EXPECT_FLOAT_EQ(off.y, -5);
  EXPECT_FLOAT_EQ(990 - off.z, 1000.0f);  // the thesis's sign gave 980
}

TEST(LegacyFilter, AtRestStaysAtIdentity) {
  ComplementaryFilter f(1.0f, 0.0f);
  for (int i = 0; i < 1000; ++i) f.update(Vec3{0, 0, 0}, Vec3{0, 0, 1}, 0.01f);
  expect_quat(f.q(), 1, 0, 0, 0);
}

TEST(LegacyFilter, ConvergesToTiltFromAccel) {
  // Board tilted 30 deg about x: gravity seen in the sensor frame is (0, sin30, cos30).
  const float a = 30.0f * 3.14159265f / 180.0f;
  Vec3 acc{0, std::sin(a), std::cos(a)};
  ComplementaryFilter f(2.0f, 0.0f);
  for (int i = 0; i < 1000; ++i) f.update(Vec3{0, 0, 0}, acc, 0.01f);
  Vec3 up = rotate(f.q(), acc);
  EXPECT_NEAR(up.x, 0, 1e-3f);
  EXPECT_NEAR(up.y, 0, 1e-3f);
  EXPECT_NEAR(up.z, 1, 1e-3f);
  EXPECT_NEAR(f.q().z, 0, 1e-4f);  // no yaw from the accel
}

TEST(LegacyFilter, IntegratesGyroAndGainIsTunable) {
  // Pure yaw rate (accel cannot see yaw): 90 deg/s for 1 s gives 90 deg about z.
  ComplementaryFilter f(1.0f, 0.0f);
  const float rate = 3.14159265f / 2;
  for (int i = 0; i < 1000; ++i) f.update(Vec3{0, 0, rate}, Vec3{0, 0, 1}, 0.001f);
  float h = std::sqrt(0.5f);
  expect_quat(f.q(), h, 0, 0, h, 2e-3f);
  // With kp = 0 the accel is ignored: a tilted accel leaves the estimate alone.
  ComplementaryFilter none(0.0f, 0.0f);
  for (int i = 0; i < 100; ++i) none.update(Vec3{0, 0, 0}, Vec3{0, 1, 0}, 0.01f);
  expect_quat(none.q(), 1, 0, 0, 0);
}

TEST(LegacyFilter, IntegralTermLearnsGyroBias) {
  ComplementaryFilter f(1.0f, 0.5f);
  for (int i = 0; i < 20000; ++i) f.update(Vec3{0.02f, -0.01f, 0}, Vec3{0, 0, 1}, 0.01f);
  EXPECT_NEAR(f.bias_radps().x, 0.02f, 2e-3f);
  EXPECT_NEAR(f.bias_radps().y, -0.01f, 2e-3f);
  Vec3 up = rotate(f.q(), Vec3{0, 0, 1});
  EXPECT_NEAR(up.z, 1, 1e-4f);
}
