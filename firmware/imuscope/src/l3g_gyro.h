// L3GD20H-family gyroscope: L3GD20H (WHO_AM_I 0xD7), L3GD20 (0xD4), L3G4200D (0xD3).
// Probed at 0x6B, 0x6A (L3GD20/H) and 0x69, 0x68 (L3G4200D). Datasheets: ST L3GD20H (2013), L3GD20, L3G4200D.
#ifndef IMUSCOPE_L3G_GYRO_H
#define IMUSCOPE_L3G_GYRO_H

#include <stdint.h>

#include "bus.h"

namespace l3g {

const uint8_t ADDRESSES[4] = {0x6B, 0x6A, 0x69, 0x68};
const uint8_t AUTO_INCREMENT = 0x80;

enum Reg : uint8_t {
  WHO_AM_I = 0x0F,
  CTRL1 = 0x20,   // DR[7:6] BW[5:4] PD[3] Zen Yen Xen  (CTRL_REG1 on the older parts)
  CTRL4 = 0x23,   // BDU[7] BLE[6] FS[5:4] ...
  STATUS = 0x27,
  OUT_X_L = 0x28, // X_L X_H Y_L Y_H Z_L Z_H, little-endian
  LOW_ODR = 0x39, // L3GD20H only: Low_ODR[0]
};

enum Chip : uint8_t {
  CHIP_NONE = 0,
  CHIP_L3GD20H = 0xD7,
  CHIP_L3GD20 = 0xD4,
  CHIP_L3G4200D = 0xD3,
};

const uint8_t CTRL1_ON = 0x0F;   // 0b00001111: PD = 1 (normal mode), Zen Yen Xen
const uint8_t CTRL4_BDU = 0x80;  // 0b10000000

// Pure conversions. Codes: -1 means "not a supported value".
bool is_known_chip(uint8_t whoami);
int8_t odr_code(uint16_t hz);                    // 100 200 400 800 (95 190 380 760 accepted) -> DR 0..3
uint16_t odr_hz(uint8_t chip, uint8_t odr_code); // nominal rate of this chip
int8_t fs_code(uint16_t dps);                    // 245/250 500 2000 -> 0b00 0b01 0b10
uint16_t fs_dps(uint8_t chip, uint8_t fs_code);  // 245 on the L3GD20H, 250 on the others
float lsb_per_dps(uint8_t fs_code);              // 8.75 17.5 70 mdps/digit
uint8_t ctrl1_value(uint8_t odr_code);           // e.g. 400 Hz: 0x8F = 0b10001111
uint8_t ctrl4_value(uint8_t fs_code);            // e.g. 245 dps: 0x80 = 0b10000000
void decode(const uint8_t raw[6], int16_t out[3]);

class Gyro {
 public:
  explicit Gyro(imu::I2cBus& bus) : bus_(bus) {}

  // Probes every address for a known WHO_AM_I, then configures it.
  bool begin(uint16_t odr_hz, uint16_t fs_dps);
  imu::BusStatus configure(uint16_t odr_hz, uint16_t fs_dps);
  imu::BusStatus read(int16_t out[3]);

  bool present() const { return chip_ != CHIP_NONE; }
  uint8_t addr() const { return present() ? addr_ : 0; }
  uint8_t chip() const { return chip_; }
  uint16_t odr_hz() const;
  uint16_t fs_dps() const;
  float lsb_per_dps() const;

 private:
  imu::I2cBus& bus_;
  uint8_t addr_ = 0;
  uint8_t chip_ = CHIP_NONE;
  uint8_t odr_code_ = 0;
  uint8_t fs_code_ = 0;
};

}  // namespace l3g

#endif
