// Register decoding, scaling and driver start-up against a fake register file.
#include <gtest/gtest.h>

#include "fake_bus.h"
#include "l3g_gyro.h"
#include "lsm303_accel.h"
#include "lsm303_mag.h"

using imu::BusStatus;

// ---- pure conversions ----

TEST(AccelRegs, ConfigValues) {
  EXPECT_EQ(lsm303a::ctrl1_value(lsm303a::odr_code(100)), 0x57);  // the thesis's 100 Hz, XYZ on
  EXPECT_EQ(lsm303a::ctrl1_value(lsm303a::odr_code(400)), 0x77);
  EXPECT_EQ(lsm303a::ctrl1_value(lsm303a::odr_code(1344)), 0x97);
  EXPECT_EQ(lsm303a::ctrl1_value(lsm303a::odr_code(1)), 0x17);
  EXPECT_EQ(lsm303a::odr_code(1620), -1);  // low-power only
  EXPECT_EQ(lsm303a::odr_code(300), -1);
  EXPECT_EQ(lsm303a::ctrl4_value(lsm303a::fs_code(2)), 0x88);  // BDU, +-2 g, HR
  EXPECT_EQ(lsm303a::ctrl4_value(lsm303a::fs_code(16)), 0xB8);
  EXPECT_EQ(lsm303a::fs_code(3), -1);
}

TEST(AccelRegs, ScalesInLsbPerG) {
  EXPECT_FLOAT_EQ(lsm303a::lsb_per_g(lsm303a::fs_code(2)), 1000.0f);
  EXPECT_FLOAT_EQ(lsm303a::lsb_per_g(lsm303a::fs_code(4)), 500.0f);
  EXPECT_FLOAT_EQ(lsm303a::lsb_per_g(lsm303a::fs_code(8)), 250.0f);
  EXPECT_FLOAT_EQ(lsm303a::lsb_per_g(lsm303a::fs_code(16)), 1000.0f / 12.0f);
}

TEST(AccelRegs, DecodeLeftJustifiedLittleEndian) {
  // +1000 counts (1 g at +-2 g) is 1000 << 4 = 0x3E80; -1 is 0xFFF0; -2048 is 0x8000; +2047 is 0x7FF0.
  const uint8_t raw[6] = {0x80, 0x3E, 0xF0, 0xFF, 0x00, 0x80};
  int16_t v[3];
  lsm303a::decode(raw, v);
  EXPECT_EQ(v[0], 1000);
  EXPECT_EQ(v[1], -1);
  EXPECT_EQ(v[2], -2048);
  const uint8_t raw2[6] = {0xF0, 0x7F, 0x0F, 0x00, 0x30, 0xFC};  // low nibble ignored
  lsm303a::decode(raw2, v);
  EXPECT_EQ(v[0], 2047);
  EXPECT_EQ(v[1], 0);
  EXPECT_EQ(v[2], -61);
}

TEST(MagRegs, ConfigValuesAndGains) {
  EXPECT_EQ(lsm303m::cra_value(lsm303m::odr_code(1500)), 0x10);  // the thesis's 15 Hz
  EXPECT_EQ(lsm303m::cra_value(lsm303m::odr_code(22000)), 0x1C);
  EXPECT_EQ(lsm303m::crb_value(lsm303m::gain_code(1300)), 0x20);
  EXPECT_EQ(lsm303m::crb_value(lsm303m::gain_code(8100)), 0xE0);
  EXPECT_EQ(lsm303m::odr_code(20000), -1);
  EXPECT_EQ(lsm303m::gain_code(1000), -1);
  EXPECT_FLOAT_EQ(lsm303m::lsb_per_gauss_xy(lsm303m::gain_code(1300)), 1100.0f);
  EXPECT_FLOAT_EQ(lsm303m::lsb_per_gauss_z(lsm303m::gain_code(1300)), 980.0f);
  EXPECT_FLOAT_EQ(lsm303m::lsb_per_gauss_xy(lsm303m::gain_code(4000)), 450.0f);
  EXPECT_FLOAT_EQ(lsm303m::lsb_per_gauss_z(lsm303m::gain_code(8100)), 205.0f);
  EXPECT_EQ(lsm303m::period_us(22000), 4545u);
  EXPECT_EQ(lsm303m::period_us(1500), 66666u);
}

TEST(MagRegs, DecodeBigEndianXZY) {
  const uint8_t raw[6] = {0x01, 0x2C, 0xFE, 0x0C, 0xFF, 0x9C};  // X=300, Z=-500, Y=-100
  int16_t v[3];
  lsm303m::decode(raw, v);
  EXPECT_EQ(v[0], 300);
  EXPECT_EQ(v[1], -100);
  EXPECT_EQ(v[2], -500);
}

TEST(GyroRegs, ConfigValuesAndScales) {
  EXPECT_EQ(l3g::ctrl1_value(l3g::odr_code(100)), 0x0F);  // the thesis's value
  EXPECT_EQ(l3g::ctrl1_value(l3g::odr_code(400)), 0x8F);
  EXPECT_EQ(l3g::ctrl1_value(l3g::odr_code(800)), 0xCF);
  EXPECT_EQ(l3g::odr_code(380), l3g::odr_code(400));
  EXPECT_EQ(l3g::odr_code(1000), -1);
  EXPECT_EQ(l3g::ctrl4_value(l3g::fs_code(245)), 0x80);
  EXPECT_EQ(l3g::ctrl4_value(l3g::fs_code(2000)), 0xA0);
  EXPECT_EQ(l3g::fs_code(1000), -1);
  EXPECT_NEAR(1000.0f / l3g::lsb_per_dps(l3g::fs_code(245)), 8.75f, 1e-4);
  EXPECT_NEAR(1000.0f / l3g::lsb_per_dps(l3g::fs_code(500)), 17.5f, 1e-4);
  EXPECT_NEAR(1000.0f / l3g::lsb_per_dps(l3g::fs_code(2000)), 70.0f, 1e-4);
  EXPECT_EQ(l3g::fs_dps(l3g::CHIP_L3GD20H, 0), 245);
  EXPECT_EQ(l3g::fs_dps(l3g::CHIP_L3G4200D, 0), 250);
  EXPECT_EQ(l3g::odr_hz(l3g::CHIP_L3GD20, 2), 380);
  EXPECT_EQ(l3g::odr_hz(l3g::CHIP_L3GD20H, 2), 400);
}

TEST(GyroRegs, DecodeLittleEndian) {
  const uint8_t raw[6] = {0x01, 0x00, 0xFF, 0xFF, 0x00, 0x80};
  int16_t v[3];
  l3g::decode(raw, v);
  EXPECT_EQ(v[0], 1);
  EXPECT_EQ(v[1], -1);
  EXPECT_EQ(v[2], -32768);
}

// ---- start-up against the fake register file ----

TEST(AccelDriver, StartsConfiguresAndReads) {
  FakeBus bus;
  FakeDevice& d = bus.accel();
  lsm303a::Accel a(bus);
  ASSERT_TRUE(a.begin(400, 4));
  EXPECT_TRUE(a.present());
  EXPECT_EQ(a.id(), 0x33);
  EXPECT_EQ(d.regs[0x20], 0x77);
  EXPECT_EQ(d.regs[0x23], 0x98);
  EXPECT_FLOAT_EQ(a.lsb_per_g(), 500.0f);
  set_accel_counts(d, -5, 10, 500);
  int16_t v[3];
  ASSERT_EQ(a.read(v), BusStatus::Ok);
  EXPECT_EQ(v[0], -5);
  EXPECT_EQ(v[1], 10);
  EXPECT_EQ(v[2], 500);
  EXPECT_EQ(bus.ops.back().reg, 0xA8);  // one burst with the auto-increment bit
  EXPECT_EQ(bus.ops.back().len, 6);
}

TEST(AccelDriver, AbsentNacks) {
  FakeBus bus;
  lsm303a::Accel a(bus);
  EXPECT_FALSE(a.begin(400, 2));
  EXPECT_FALSE(a.present());
  EXPECT_FLOAT_EQ(a.lsb_per_g(), 0.0f);
}

TEST(AccelDriver, BusTimeoutIsReported) {
  FakeBus bus;
  bus.accel().fail = BusStatus::Timeout;
  lsm303a::Accel a(bus);
  EXPECT_FALSE(a.begin(400, 2));
  EXPECT_LE(bus.ops.size(), 2u);  // gave up at once
}

TEST(AccelDriver, DeviceThatIgnoresWritesIsNotAccepted) {
  FakeBus bus;
  bus.accel().ignore_writes = true;
  lsm303a::Accel a(bus);
  EXPECT_FALSE(a.begin(400, 2));
}

TEST(AccelDriver, UnsupportedValuesRejectedWithoutBusTraffic) {
  FakeBus bus;
  bus.accel();
  lsm303a::Accel a(bus);
  ASSERT_TRUE(a.begin(400, 2));
  size_t ops = bus.ops.size();
  EXPECT_EQ(a.configure(333, 2), BusStatus::Other);
  EXPECT_EQ(a.configure(400, 3), BusStatus::Other);
  EXPECT_EQ(bus.ops.size(), ops);
  EXPECT_EQ(a.odr_hz(), 400);
}

TEST(MagDriver, StartsContinuousAndReadsXZYOrder) {
  FakeBus bus;
  FakeDevice& d = bus.mag();
  lsm303m::Mag m(bus);
  ASSERT_TRUE(m.begin(22000, 1300));
  EXPECT_EQ(m.id(), 0x48);
  EXPECT_EQ(d.regs[0x00], 0x1C);
  EXPECT_EQ(d.regs[0x01], 0x20);
  EXPECT_EQ(d.regs[0x02], 0x00);
  set_mag_counts(d, 123, -456, 789);
  int16_t v[3];
  ASSERT_EQ(m.read(v), BusStatus::Ok);
  EXPECT_EQ(v[0], 123);
  EXPECT_EQ(v[1], -456);
  EXPECT_EQ(v[2], 789);
  EXPECT_EQ(bus.ops.back().reg, 0x03);  // no auto-increment bit on the mag
  bool ready = true;
  d.regs[0x09] = 0x00;
  ASSERT_EQ(m.data_ready(ready), BusStatus::Ok);
  EXPECT_FALSE(ready);
  d.regs[0x09] = 0x01;
  ASSERT_EQ(m.data_ready(ready), BusStatus::Ok);
  EXPECT_TRUE(ready);
}

TEST(MagDriver, WrongIdentityOrNackRejected) {
  FakeBus bus;
  lsm303m::Mag m(bus);
  EXPECT_FALSE(m.begin(22000, 1300));
  bus.mag().regs[0x0A] = 0x00;
  EXPECT_FALSE(m.begin(22000, 1300));
  EXPECT_FALSE(m.present());
}

struct GyroVariant {
  uint8_t addr, whoami;
  uint16_t fs0_dps, odr400_hz;
};

class GyroProbe : public ::testing::TestWithParam<GyroVariant> {};

TEST_P(GyroProbe, FindsEachWhoAmIAtEachAddress) {
  GyroVariant v = GetParam();
  FakeBus bus;
  FakeDevice& d = bus.gyro(v.addr, v.whoami);
  l3g::Gyro g(bus);
  ASSERT_TRUE(g.begin(400, 245));
  EXPECT_EQ(g.addr(), v.addr);
  EXPECT_EQ(g.chip(), v.whoami);
  EXPECT_EQ(g.fs_dps(), v.fs0_dps);
  EXPECT_EQ(g.odr_hz(), v.odr400_hz);
  EXPECT_EQ(d.regs[0x20], 0x8F);
  EXPECT_EQ(d.regs[0x23], 0x80);
  set_gyro_counts(d, -300, 0, 7);
  int16_t out[3];
  ASSERT_EQ(g.read(out), BusStatus::Ok);
  EXPECT_EQ(out[0], -300);
  EXPECT_EQ(out[2], 7);
  EXPECT_EQ(bus.ops.back().reg, 0xA8);
}

INSTANTIATE_TEST_SUITE_P(Variants, GyroProbe,
                         ::testing::Values(GyroVariant{0x6B, 0xD7, 245, 400}, GyroVariant{0x6A, 0xD7, 245, 400},
                                           GyroVariant{0x6B, 0xD4, 250, 380}, GyroVariant{0x6A, 0xD4, 250, 380},
                                           GyroVariant{0x69, 0xD3, 250, 400}, GyroVariant{0x68, 0xD3, 250, 400}));

TEST(GyroDriver, ProbesInOrderAndSkipsForeignChips) {
  FakeBus bus;
  bus.gyro(0x68, 0x68);  // e.g. an MPU-6050 at 0x68: not ours
  bus.gyro(0x69, 0xD3);
  l3g::Gyro g(bus);
  ASSERT_TRUE(g.begin(200, 500));
  EXPECT_EQ(g.addr(), 0x69);
  EXPECT_FLOAT_EQ(g.lsb_per_dps(), 1000.0f / 17.5f);
}

TEST(GyroDriver, NoneFoundWhenAllNack) {
  FakeBus bus;
  l3g::Gyro g(bus);
  EXPECT_FALSE(g.begin(400, 245));
  EXPECT_FALSE(g.present());
  EXPECT_EQ(g.addr(), 0);
  EXPECT_EQ(bus.ops.size(), 4u);  // one WHO_AM_I per candidate address
}

TEST(GyroDriver, TimeoutOnEveryAddressGivesUp) {
  FakeBus bus;
  bus.all_fail = BusStatus::Timeout;
  l3g::Gyro g(bus);
  EXPECT_FALSE(g.begin(400, 245));
  EXPECT_EQ(bus.ops.size(), 4u);
}

TEST(GyroDriver, L3GD20HLeavesLowOdrMode) {
  FakeBus bus;
  FakeDevice& d = bus.gyro(0x6B, 0xD7);
  d.regs[0x39] = 0x01;
  l3g::Gyro g(bus);
  ASSERT_TRUE(g.begin(400, 245));
  EXPECT_EQ(d.regs[0x39], 0x00);
}
