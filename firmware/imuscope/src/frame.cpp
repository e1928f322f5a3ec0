#include "frame.h"

#include <string.h>

#include "cobs.h"
#include "crc16.h"

namespace proto {

namespace {

// Little-endian field writer over a fixed buffer.
struct Writer {
  uint8_t* p;
  void u8(uint8_t v) { *p++ = v; }
  void u16(uint16_t v) {
    u8((uint8_t)v);
    u8((uint8_t)(v >> 8));
  }
  void u32(uint32_t v) {
    u16((uint16_t)v);
    u16((uint16_t)(v >> 16));
  }
  void i16(int16_t v) { u16((uint16_t)v); }
  void f32(float v) {
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);  // IEEE 754 binary32 on both AVR and the host
    u32(bits);
  }
};

}  // namespace

uint8_t encode_frame(uint8_t type, const uint8_t* payload, uint8_t len, uint8_t* out) {
  if (len > MAX_RAW - 3) return 0;
  uint8_t raw[MAX_RAW];
  raw[0] = type;
  memcpy(raw + 1, payload, len);
  uint16_t crc = imu::crc16(raw, 1u + len);
  raw[1 + len] = (uint8_t)crc;
  raw[2 + len] = (uint8_t)(crc >> 8);
  size_t n = imu::cobs_encode(raw, 3u + len, out, MAX_WIRE - 1);
  if (n == 0) return 0;
  out[n] = 0x00;
  return (uint8_t)(n + 1);
}

uint8_t encode_sample(const SampleFrame& s, uint8_t* out) {
  uint8_t payload[SAMPLE_PAYLOAD];
  Writer w{payload};
  w.u16(s.seq);
  w.u32(s.t_us);
  for (uint8_t i = 0; i < 3; ++i) w.i16(s.accel[i]);
  for (uint8_t i = 0; i < 3; ++i) w.i16(s.gyro[i]);
  for (uint8_t i = 0; i < 3; ++i) w.i16(s.mag[i]);
  w.u8(s.flags);
  return encode_frame(T_SAMPLE, payload, SAMPLE_PAYLOAD, out);
}

uint8_t encode_info(const InfoFrame& f, uint8_t* out) {
  uint8_t payload[INFO_PAYLOAD];
  Writer w{payload};
  w.u8(VERSION);
  for (uint8_t i = 0; i < 3; ++i) w.u8(f.fw_version[i]);
  w.u8(f.streaming);
  w.u16(f.sample_rate_hz);
  w.u32(f.baud);
  w.u8(f.accel_addr);
  w.u8(f.accel_id);
  w.u16(f.accel_odr_hz);
  w.u16(f.accel_fs_g);
  w.f32(f.accel_lsb_per_g);
  w.u8(f.gyro_addr);
  w.u8(f.gyro_whoami);
  w.u16(f.gyro_odr_hz);
  w.u16(f.gyro_fs_dps);
  w.f32(f.gyro_lsb_per_dps);
  w.u8(f.mag_addr);
  w.u8(f.mag_id);
  w.u16(f.mag_odr_chz);
  w.u16(f.mag_fs_mgauss);
  w.f32(f.mag_lsb_per_gauss_xy);
  w.f32(f.mag_lsb_per_gauss_z);
  return encode_frame(T_INFO, payload, INFO_PAYLOAD, out);
}

uint8_t encode_ack(uint8_t command, uint8_t status, uint8_t* out) {
  const uint8_t payload[2] = {command, status};
  return encode_frame(T_ACK, payload, 2, out);
}

}  // namespace proto
