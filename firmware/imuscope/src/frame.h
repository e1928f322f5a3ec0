// Frame encoding (device -> host): type | payload | CRC-16 (LE), COBS-encoded, 0x00-terminated.
#ifndef IMUSCOPE_FRAME_H
#define IMUSCOPE_FRAME_H

#include <stdint.h>

#include "protocol.h"

namespace proto {

struct SampleFrame {
  uint16_t seq;
  uint32_t t_us;
  int16_t accel[3];  // counts, x y z
  int16_t gyro[3];
  int16_t mag[3];    // x y z (already reordered from the chip's X Z Y)
  uint8_t flags;
};

struct InfoFrame {
  uint8_t fw_version[3];
  uint8_t streaming;
  uint16_t sample_rate_hz;
  uint32_t baud;
  uint8_t accel_addr, accel_id;     // addr 0: not found
  uint16_t accel_odr_hz, accel_fs_g;
  float accel_lsb_per_g;
  uint8_t gyro_addr, gyro_whoami;
  uint16_t gyro_odr_hz, gyro_fs_dps;
  float gyro_lsb_per_dps;
  uint8_t mag_addr, mag_id;
  uint16_t mag_odr_chz, mag_fs_mgauss;
  float mag_lsb_per_gauss_xy, mag_lsb_per_gauss_z;
};

// Wraps a payload into a wire frame in `out` (>= MAX_WIRE bytes). Returns the wire length
// including the 0x00 delimiter, or 0 if the payload is too long.
uint8_t encode_frame(uint8_t type, const uint8_t* payload, uint8_t len, uint8_t* out);

uint8_t encode_sample(const SampleFrame& s, uint8_t* out);
uint8_t encode_info(const InfoFrame& info, uint8_t* out);
uint8_t encode_ack(uint8_t command, uint8_t status, uint8_t* out);

}  // namespace proto

#endif
