#include <gtest/gtest.h>

#include "scheduler.h"

TEST(Scheduler, FiresOncePerPeriod) {
  imu::Scheduler s;
  uint16_t skipped;
  s.start(1000, 200);
  EXPECT_TRUE(s.due(1000, skipped));
  EXPECT_FALSE(s.due(1000, skipped));
  EXPECT_FALSE(s.due(5999, skipped));
  EXPECT_TRUE(s.due(6000, skipped));
  EXPECT_EQ(skipped, 0);
  EXPECT_TRUE(s.due(11003, skipped));  // late but within the slot: no skip, grid kept
  EXPECT_TRUE(s.due(16000, skipped));
}

TEST(Scheduler, SkipsMissedSlotsWithoutBursting) {
  imu::Scheduler s;
  uint16_t skipped;
  s.start(0, 100);
  ASSERT_TRUE(s.due(0, skipped));
  EXPECT_TRUE(s.due(35000, skipped));  // slots at 10k, 20k, 30k: one sample, two skipped
  EXPECT_EQ(skipped, 2);
  EXPECT_FALSE(s.due(39999, skipped));
  EXPECT_TRUE(s.due(40000, skipped));
  EXPECT_EQ(skipped, 0);
}

TEST(Scheduler, ExactAverageRateForNonDivisors) {
  imu::Scheduler s;
  uint16_t skipped;
  s.start(0, 300);  // 3333.33 us
  int n = 0;
  for (uint32_t t = 0; t < 1000000; t += 4) n += s.due(t, skipped);  // micros() steps of 4 us
  EXPECT_EQ(n, 300);
}

TEST(Scheduler, SurvivesMicrosWrap) {
  imu::Scheduler s;
  uint16_t skipped;
  uint32_t t0 = 0xFFFFF000u;
  s.start(t0, 1000);
  int n = 0;
  for (uint32_t k = 0; k < 10000; ++k) n += s.due(t0 + k, skipped);
  EXPECT_EQ(n, 10);
  EXPECT_EQ(skipped, 0);
}

TEST(Scheduler, LongStallRestartsGrid) {
  imu::Scheduler s;
  uint16_t skipped;
  s.start(0, 1000);
  ASSERT_TRUE(s.due(0, skipped));
  EXPECT_TRUE(s.due(60000000, skipped));
  EXPECT_FALSE(s.due(60000500, skipped));
  EXPECT_TRUE(s.due(60001000, skipped));
}
