// LSM303DLHC accelerometer (I2C 0x19). Datasheet: ST DocID018771 (2013).
#ifndef IMUSCOPE_LSM303_ACCEL_H
#define IMUSCOPE_LSM303_ACCEL_H

#include <stdint.h>

#include "bus.h"

namespace lsm303a {

const uint8_t ADDR = 0x19;
const uint8_t AUTO_INCREMENT = 0x80;  // bit 7 of the sub-address

enum Reg : uint8_t {
  WHO_AM_I_A = 0x0F,   // undocumented on the DLHC (reads 0x33 on most parts): reported, not required
  CTRL_REG1_A = 0x20,  // ODR[7:4] LPen[3] Zen Yen Xen
  CTRL_REG4_A = 0x23,  // BDU[7] BLE[6] FS[5:4] HR[3] 0 0 SIM[0]
  STATUS_REG_A = 0x27,
  OUT_X_L_A = 0x28,    // X_L X_H Y_L Y_H Z_L Z_H, little-endian, left-justified 12 bit
};

// CTRL_REG1_A values
const uint8_t CTRL1_XYZ_ON = 0x07;  // 0b00000111: Zen Yen Xen, LPen = 0 (normal mode)
// CTRL_REG4_A values
const uint8_t CTRL4_BDU = 0x80;     // 0b10000000: output registers update together
const uint8_t CTRL4_HR = 0x08;      // 0b00001000: high resolution (12 bit)

// Pure conversions. Codes: -1 means "not a supported value".
int8_t odr_code(uint16_t hz);          // 1 10 25 50 100 200 400 1344 -> 0b0001..0b1001
int8_t fs_code(uint16_t g);            // 2 4 8 16 -> 0b00..0b11
float lsb_per_g(uint8_t fs_code);      // counts per g of the 12-bit value (1 2 4 12 mg/LSB)
uint8_t ctrl1_value(uint8_t odr_code); // e.g. 400 Hz: 0x77 = 0b01110111
uint8_t ctrl4_value(uint8_t fs_code);  // e.g. +-2 g: 0x88 = 0b10001000
// 6 output bytes -> x y z counts (12-bit, sign-extended: the left-justified value >> 4).
void decode(const uint8_t raw[6], int16_t out[3]);

class Accel {
 public:
  explicit Accel(imu::I2cBus& bus) : bus_(bus) {}

  // Probes 0x19, writes the configuration and reads it back. False: absent or not answering.
  bool begin(uint16_t odr_hz, uint16_t fs_g);
  imu::BusStatus configure(uint16_t odr_hz, uint16_t fs_g);  // BusStatus::Other: unsupported value
  imu::BusStatus read(int16_t out[3]);

  bool present() const { return present_; }
  uint8_t id() const { return id_; }
  uint16_t odr_hz() const { return odr_hz_; }
  uint16_t fs_g() const { return fs_g_; }
  float lsb_per_g() const;

 private:
  imu::I2cBus& bus_;
  bool present_ = false;
  uint8_t id_ = 0;
  uint16_t odr_hz_ = 0;
  uint16_t fs_g_ = 0;
};

}  // namespace lsm303a

#endif
