#include "lsm303_mag.h"

namespace lsm303m {

using imu::BusStatus;

static const uint16_t ODR_CHZ[8] = {75, 150, 300, 750, 1500, 3000, 7500, 22000};
static const uint16_t FS_MGAUSS[7] = {1300, 1900, 2500, 4000, 4700, 5600, 8100};
static const uint16_t GAIN_XY[7] = {1100, 855, 670, 450, 400, 330, 230};
static const uint16_t GAIN_Z[7] = {980, 760, 600, 400, 355, 295, 205};

int8_t odr_code(uint16_t chz) {
  for (uint8_t i = 0; i < 8; ++i)
    if (ODR_CHZ[i] == chz) return (int8_t)i;
  return -1;
}

int8_t gain_code(uint16_t mgauss) {
  for (uint8_t i = 0; i < 7; ++i)
    if (FS_MGAUSS[i] == mgauss) return (int8_t)(i + 1);
  return -1;
}

float lsb_per_gauss_xy(uint8_t gain_code) { return gain_code >= 1 && gain_code <= 7 ? GAIN_XY[gain_code - 1] : 0.0f; }
float lsb_per_gauss_z(uint8_t gain_code) { return gain_code >= 1 && gain_code <= 7 ? GAIN_Z[gain_code - 1] : 0.0f; }
uint8_t cra_value(uint8_t odr_code) { return (uint8_t)(odr_code << 2); }
uint8_t crb_value(uint8_t gain_code) { return (uint8_t)(gain_code << 5); }
uint32_t period_us(uint16_t chz) { return chz ? 100000000UL / chz : 0; }

void decode(const uint8_t raw[6], int16_t out[3]) {
  int16_t x = (int16_t)((uint16_t)raw[0] << 8 | raw[1]);
  int16_t z = (int16_t)((uint16_t)raw[2] << 8 | raw[3]);
  int16_t y = (int16_t)((uint16_t)raw[4] << 8 | raw[5]);
  out[0] = x;
  out[1] = y;
  out[2] = z;
}

bool Mag::begin(uint16_t odr_chz, uint16_t fs_mgauss) {
  present_ = false;
  uint8_t id;
  if (bus_.read(ADDR, IRA_REG_M, &id, 1) != BusStatus::Ok) return false;
  if (id != IRA_VALUE) return false;
  if (configure(odr_chz, fs_mgauss) != BusStatus::Ok) return false;
  if (bus_.write(ADDR, MR_REG_M, MR_CONTINUOUS) != BusStatus::Ok) return false;
  id_ = id;
  present_ = true;
  return true;
}

BusStatus Mag::configure(uint16_t odr_chz, uint16_t fs_mgauss) {
  int8_t odr = odr_code(odr_chz), gn = gain_code(fs_mgauss);
  if (odr < 0 || gn < 0) return BusStatus::Other;
  BusStatus st = bus_.write(ADDR, CRA_REG_M, cra_value((uint8_t)odr));
  if (st == BusStatus::Ok) st = bus_.write(ADDR, CRB_REG_M, crb_value((uint8_t)gn));
  if (st == BusStatus::Ok) {
    odr_chz_ = odr_chz;
    fs_mgauss_ = fs_mgauss;
  }
  return st;
}

BusStatus Mag::data_ready(bool& ready) {
  uint8_t sr = 0;
  BusStatus st = bus_.read(ADDR, SR_REG_M, &sr, 1);
  ready = st == BusStatus::Ok && (sr & SR_DRDY);
  return st;
}

BusStatus Mag::read(int16_t out[3]) {
  uint8_t raw[6];
  BusStatus st = bus_.read(ADDR, OUT_X_H_M, raw, 6);
  if (st == BusStatus::Ok) decode(raw, out);
  return st;
}

float Mag::lsb_per_gauss_xy() const { return present_ ? lsm303m::lsb_per_gauss_xy((uint8_t)gain_code(fs_mgauss_)) : 0.0f; }
float Mag::lsb_per_gauss_z() const { return present_ ? lsm303m::lsb_per_gauss_z((uint8_t)gain_code(fs_mgauss_)) : 0.0f; }

}  // namespace lsm303m
