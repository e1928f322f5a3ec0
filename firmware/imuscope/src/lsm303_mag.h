// LSM303DLHC magnetometer (I2C 0x1E). Datasheet: ST DocID018771 (2013).
#ifndef IMUSCOPE_LSM303_MAG_H
#define IMUSCOPE_LSM303_MAG_H

#include <stdint.h>

#include "bus.h"

namespace lsm303m {

const uint8_t ADDR = 0x1E;

enum Reg : uint8_t {
  CRA_REG_M = 0x00,  // TEMP_EN[7] 0 0 DO[4:2] 0 0
  CRB_REG_M = 0x01,  // GN[7:5] 0 0 0 0 0
  MR_REG_M = 0x02,   // 0 0 0 0 0 0 MD[1:0]
  OUT_X_H_M = 0x03,  // X_H X_L Z_H Z_L Y_H Y_L: big-endian, order X Z Y; auto-increment always on
  SR_REG_M = 0x09,   // LOCK[1] DRDY[0]
  IRA_REG_M = 0x0A,  // identification: 0x48 ('H'); IRB 0x34, IRC 0x33
};

const uint8_t MR_CONTINUOUS = 0x00;  // 0b00000000: continuous conversion
const uint8_t SR_DRDY = 0x01;        // 0b00000001: new data ready
const uint8_t IRA_VALUE = 0x48;

// Pure conversions. Codes: -1 means "not a supported value".
int8_t odr_code(uint16_t chz);        // centi-Hz 75 150 300 750 1500 3000 7500 22000 -> DO 0..7
int8_t gain_code(uint16_t mgauss);    // 1300 1900 2500 4000 4700 5600 8100 -> GN 1..7
float lsb_per_gauss_xy(uint8_t gain_code);  // 1100 855 670 450 400 330 230
float lsb_per_gauss_z(uint8_t gain_code);   //  980 760 600 400 355 295 205
uint8_t cra_value(uint8_t odr_code);  // e.g. 220 Hz: 0x1C = 0b00011100
uint8_t crb_value(uint8_t gain_code); // e.g. +-1.3 gauss: 0x20 = 0b00100000
uint32_t period_us(uint16_t chz);     // time between conversions
// 6 output bytes (X Z Y, big-endian) -> x y z counts.
void decode(const uint8_t raw[6], int16_t out[3]);

class Mag {
 public:
  explicit Mag(imu::I2cBus& bus) : bus_(bus) {}

  bool begin(uint16_t odr_chz, uint16_t fs_mgauss);
  imu::BusStatus configure(uint16_t odr_chz, uint16_t fs_mgauss);  // Other: unsupported value
  imu::BusStatus data_ready(bool& ready);
  imu::BusStatus read(int16_t out[3]);

  bool present() const { return present_; }
  uint8_t id() const { return id_; }
  uint16_t odr_chz() const { return odr_chz_; }
  uint16_t fs_mgauss() const { return fs_mgauss_; }
  float lsb_per_gauss_xy() const;
  float lsb_per_gauss_z() const;

 private:
  imu::I2cBus& bus_;
  bool present_ = false;
  uint8_t id_ = 0;
  uint16_t odr_chz_ = 0;
  uint16_t fs_mgauss_ = 0;
};

}  // namespace lsm303m

#endif
