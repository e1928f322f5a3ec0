// Frame encoding and command parsing against protocol/golden_vectors.json.
#include <gtest/gtest.h>

#include <cstring>
#include <set>

#include "cobs.h"
#include "command.h"
#include "crc16.h"
#include "frame.h"
#include "golden.h"

using namespace proto;

static std::vector<uint8_t> wire_of(const uint8_t* p, uint8_t n) { return std::vector<uint8_t>(p, p + n); }

static void fill3(int16_t out[3], const json::Value& v) {
  for (int i = 0; i < 3; ++i) out[i] = (int16_t)v[i].integer();
}

static SampleFrame sample_from(const json::Value& f) {
  SampleFrame s;
  s.seq = (uint16_t)f["seq"].integer();
  s.t_us = (uint32_t)f["t_us"].integer();
  fill3(s.accel, f["accel"]);
  fill3(s.gyro, f["gyro"]);
  fill3(s.mag, f["mag"]);
  s.flags = (uint8_t)f["flags"].integer();
  return s;
}

static InfoFrame info_from(const json::Value& f) {
  InfoFrame i;
  memset(&i, 0, sizeof i);
  for (int k = 0; k < 3; ++k) i.fw_version[k] = (uint8_t)f["fw_version"][k].integer();
  i.streaming = (uint8_t)f["streaming"].integer();
  i.sample_rate_hz = (uint16_t)f["sample_rate_hz"].integer();
  i.baud = (uint32_t)f["baud"].integer();
  const json::Value &a = f["accel"], &g = f["gyro"], &m = f["mag"];
  i.accel_addr = (uint8_t)a["addr"].integer();
  i.accel_id = (uint8_t)a["id"].integer();
  i.accel_odr_hz = (uint16_t)a["odr_hz"].integer();
  i.accel_fs_g = (uint16_t)a["fs_g"].integer();
  i.accel_lsb_per_g = (float)a["lsb_per_g"].num;
  i.gyro_addr = (uint8_t)g["addr"].integer();
  i.gyro_whoami = (uint8_t)g["whoami"].integer();
  i.gyro_odr_hz = (uint16_t)g["odr_hz"].integer();
  i.gyro_fs_dps = (uint16_t)g["fs_dps"].integer();
  i.gyro_lsb_per_dps = (float)g["lsb_per_dps"].num;
  i.mag_addr = (uint8_t)m["addr"].integer();
  i.mag_id = (uint8_t)m["id"].integer();
  i.mag_odr_chz = (uint16_t)m["odr_chz"].integer();
  i.mag_fs_mgauss = (uint16_t)m["fs_mgauss"].integer();
  i.mag_lsb_per_gauss_xy = (float)m["lsb_per_gauss_xy"].num;
  i.mag_lsb_per_gauss_z = (float)m["lsb_per_gauss_z"].num;
  return i;
}

TEST(GoldenFile, HasEveryFrameType) {
  std::set<std::string> types;
  for (const json::Value* c : golden_cases("frame")) types.insert((*c)["type"].str);
  for (const char* t : {"INFO", "SAMPLE", "ACK", "GET_INFO", "START", "STOP", "SET_ODR", "SET_FS"})
    EXPECT_TRUE(types.count(t)) << t;
  EXPECT_EQ(golden()["protocol_version"].integer(), VERSION);
}

TEST(Frames, DeviceFramesMatchGoldenBytes) {
  int checked = 0;
  for (const json::Value* c : golden_cases("frame")) {
    const json::Value& f = (*c)["fields"];
    const std::string& type = (*c)["type"].str;
    uint8_t out[MAX_WIRE];
    uint8_t n;
    if (type == "SAMPLE") {
      n = encode_sample(sample_from(f), out);
    } else if (type == "INFO") {
      ASSERT_EQ(f["protocol_version"].integer(), VERSION);
      n = encode_info(info_from(f), out);
    } else if (type == "ACK") {
      n = encode_ack((uint8_t)f["command"].integer(), (uint8_t)f["status"].integer(), out);
    } else {
      continue;
    }
    EXPECT_EQ(wire_of(out, n), json::hex((*c)["wire_hex"].str)) << (*c)["name"].str;
    ++checked;
  }
  EXPECT_GE(checked, 7);
}

TEST(Frames, RawHexIsTypePayloadCrcLittleEndian) {
  for (const json::Value* c : golden_cases("frame")) {
    std::vector<uint8_t> raw = json::hex((*c)["raw_hex"].str);
    std::vector<uint8_t> wire = json::hex((*c)["wire_hex"].str);
    ASSERT_GE(raw.size(), 3u);
    EXPECT_EQ(raw[0], (*c)["type_byte"].integer());
    uint16_t crc = imu::crc16(raw.data(), raw.size() - 2);
    EXPECT_EQ(raw[raw.size() - 2], crc & 0xFF) << (*c)["name"].str;
    EXPECT_EQ(raw[raw.size() - 1], crc >> 8) << (*c)["name"].str;
    ASSERT_EQ(wire.back(), 0x00);
    std::vector<uint8_t> dec(wire.size());
    int n = imu::cobs_decode(wire.data(), wire.size() - 1, dec.data(), dec.size());
    dec.resize(n < 0 ? 0 : n);
    EXPECT_EQ(dec, raw) << (*c)["name"].str;
  }
}

TEST(Frames, SampleSizeOnTheWire) {
  SampleFrame s = {};
  uint8_t out[MAX_WIRE];
  EXPECT_EQ(encode_sample(s, out), SAMPLE_WIRE);
  EXPECT_EQ(SAMPLE_WIRE, 30);
}

TEST(Frames, TooLongPayloadRejected) {
  uint8_t payload[MAX_RAW] = {}, out[MAX_WIRE];
  EXPECT_EQ(encode_frame(T_INFO, payload, MAX_RAW - 2, out), 0);
  EXPECT_GT(encode_frame(T_INFO, payload, MAX_RAW - 3, out), 0);
}

static bool feed_all(CommandReader& r, const std::vector<uint8_t>& wire, ParseResult& res, Command& cmd) {
  bool done = false;
  for (uint8_t b : wire) done = r.feed(b, res, cmd);
  return done;
}

TEST(Commands, GoldenCommandsParse) {
  int checked = 0;
  for (const json::Value* c : golden_cases("frame")) {
    if ((*c)["direction"].str != "host_to_device") continue;
    CommandReader r;
    ParseResult res;
    Command cmd;
    ASSERT_TRUE(feed_all(r, json::hex((*c)["wire_hex"].str), res, cmd)) << (*c)["name"].str;
    ASSERT_EQ(res, ParseResult::Ok) << (*c)["name"].str;
    EXPECT_EQ(cmd.type, (*c)["type_byte"].integer());
    const json::Value& f = (*c)["fields"];
    if (f.has("target")) {
      EXPECT_EQ(cmd.target, f["target"].integer());
      EXPECT_EQ(cmd.value, f["value"].integer());
    }
    ++checked;
  }
  EXPECT_GE(checked, 10);
}

TEST(Commands, GoldenInvalidFramesRejected) {
  int checked = 0;
  for (const json::Value* c : golden_cases("invalid")) {
    CommandReader r;
    ParseResult res;
    Command cmd;
    ASSERT_TRUE(feed_all(r, json::hex((*c)["wire_hex"].str), res, cmd));
    const std::string& reason = (*c)["reason"].str;
    ParseResult want = reason == "crc" ? ParseResult::CrcError
                       : reason == "cobs" ? ParseResult::CobsError
                       : reason == "length" ? ParseResult::LengthError
                       : reason == "unknown_type" ? ParseResult::UnknownType
                       : ParseResult::BadLength;
    EXPECT_EQ(res, want) << (*c)["name"].str;
    if ((*c).has("type_byte")) {
      EXPECT_EQ(cmd.type, (*c)["type_byte"].integer());
    }
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

TEST(Commands, ResyncsAfterNoiseAndOverflow) {
  CommandReader r;
  ParseResult res;
  Command cmd;
  std::vector<uint8_t> noise(40, 0x55);  // longer than any command
  EXPECT_FALSE(feed_all(r, noise, res, cmd));
  EXPECT_TRUE(r.feed(0x00, res, cmd));
  EXPECT_EQ(res, ParseResult::Overflow);
  EXPECT_TRUE(r.feed(0x00, res, cmd));
  EXPECT_EQ(res, ParseResult::Empty);
  std::vector<uint8_t> garbage = {0x12, 0x34};
  garbage.push_back(0);
  ASSERT_TRUE(feed_all(r, garbage, res, cmd));
  EXPECT_NE(res, ParseResult::Ok);
  ASSERT_TRUE(feed_all(r, json::hex(golden_case("cmd_start")["wire_hex"].str), res, cmd));
  EXPECT_EQ(res, ParseResult::Ok);
  EXPECT_EQ(cmd.type, T_START);
}

TEST(Commands, EveryFlippedBitIsRejected) {
  std::vector<uint8_t> good = json::hex(golden_case("cmd_set_odr_rate_400hz")["wire_hex"].str);
  for (size_t i = 0; i + 1 < good.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::vector<uint8_t> w = good;
      w[i] ^= (uint8_t)(1 << bit);
      CommandReader r;
      ParseResult res = ParseResult::Ok;
      Command cmd;
      bool any_ok = false;
      for (uint8_t b : w)
        if (r.feed(b, res, cmd) && res == ParseResult::Ok) any_ok = true;
      EXPECT_FALSE(any_ok) << "byte " << i << " bit " << bit;
    }
  }
}
