#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "cobs.h"
#include "crc16.h"
#include "golden.h"

TEST(Crc16, CheckValueIsCcittFalse) {
  const char* s = "123456789";
  EXPECT_EQ(imu::crc16((const uint8_t*)s, 9), 0x29B1);
}

TEST(Crc16, EmptyIsInit) { EXPECT_EQ(imu::crc16(nullptr, 0), 0xFFFF); }

TEST(Crc16, IncrementalEqualsWhole) {
  const uint8_t d[] = {1, 2, 3, 4, 5, 0, 0xFF};
  uint16_t crc = imu::crc16(d, 3);
  crc = imu::crc16(d + 3, 4, crc);
  EXPECT_EQ(crc, imu::crc16(d, 7));
}

TEST(Crc16, GoldenVectors) {
  auto cases = golden_cases("crc");
  ASSERT_GE(cases.size(), 2u);
  for (const json::Value* c : cases) {
    std::vector<uint8_t> in = json::hex((*c)["input_hex"].str);
    EXPECT_EQ(imu::crc16(in.data(), in.size()), (*c)["crc"].integer()) << (*c)["name"].str;
  }
}

TEST(Cobs, GoldenVectorsEncodeAndDecode) {
  auto cases = golden_cases("cobs");
  ASSERT_GE(cases.size(), 5u);
  for (const json::Value* c : cases) {
    std::vector<uint8_t> dec = json::hex((*c)["decoded_hex"].str);
    std::vector<uint8_t> enc = json::hex((*c)["encoded_hex"].str);
    std::vector<uint8_t> out(imu::cobs_max_encoded(dec.size()));
    size_t n = imu::cobs_encode(dec.data(), dec.size(), out.data(), out.size());
    out.resize(n);
    EXPECT_EQ(out, enc) << (*c)["name"].str;
    std::vector<uint8_t> back(dec.size() + 1);
    int m = imu::cobs_decode(enc.data(), enc.size(), back.data(), back.size());
    ASSERT_EQ(m, (int)dec.size()) << (*c)["name"].str;
    back.resize(m);
    EXPECT_EQ(back, dec) << (*c)["name"].str;
  }
}

TEST(Cobs, EncodedHasNoZeroAndRoundTripsRandom) {
  std::mt19937 rng(1234);
  for (int iter = 0; iter < 2000; ++iter) {
    size_t len = rng() % 600;
    std::vector<uint8_t> in(len);
    for (auto& b : in) b = (rng() % 4 == 0) ? 0 : (uint8_t)rng();
    std::vector<uint8_t> enc(imu::cobs_max_encoded(len));
    size_t n = imu::cobs_encode(in.data(), len, enc.data(), enc.size());
    ASSERT_GT(n, 0u);
    for (size_t i = 0; i < n; ++i) ASSERT_NE(enc[i], 0);
    std::vector<uint8_t> dec(len + 1);
    int m = imu::cobs_decode(enc.data(), n, dec.data(), dec.size());
    ASSERT_EQ(m, (int)len);
    dec.resize(len);
    ASSERT_EQ(dec, in);
  }
}

TEST(Cobs, EncodeRejectsSmallBuffer) {
  uint8_t in[3] = {1, 2, 3}, out[3];
  EXPECT_EQ(imu::cobs_encode(in, 3, out, sizeof out), 0u);
}

TEST(Cobs, DecodeRejectsMalformed) {
  uint8_t out[16];
  const uint8_t past_end[] = {0x05, 0x11, 0x22, 0x33};
  EXPECT_EQ(imu::cobs_decode(past_end, sizeof past_end, out, sizeof out), -1);
  const uint8_t zero_inside[] = {0x03, 0x11, 0x00};
  EXPECT_EQ(imu::cobs_decode(zero_inside, sizeof zero_inside, out, sizeof out), -1);
  const uint8_t zero_code[] = {0x00};
  EXPECT_EQ(imu::cobs_decode(zero_code, 1, out, sizeof out), -1);
  const uint8_t too_long[] = {0x04, 1, 2, 3};
  EXPECT_EQ(imu::cobs_decode(too_long, sizeof too_long, out, 2), -1);
}

TEST(Cobs, DecodeInPlace) {
  uint8_t buf[] = {0x02, 0x11, 0x02, 0x22, 0x01, 0x02, 0x33};
  int n = imu::cobs_decode(buf, sizeof buf, buf, sizeof buf);
  ASSERT_EQ(n, 6);
  const uint8_t want[] = {0x11, 0x00, 0x22, 0x00, 0x00, 0x33};
  EXPECT_EQ(0, memcmp(buf, want, 6));
}
