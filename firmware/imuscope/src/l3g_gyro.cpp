#include "l3g_gyro.h"

namespace l3g {

using imu::BusStatus;

bool is_known_chip(uint8_t w) { return w == CHIP_L3GD20H || w == CHIP_L3GD20 || w == CHIP_L3G4200D; }

int8_t odr_code(uint16_t hz) {
  switch (hz) {
    case 100: case 95: return 0;
    case 200: case 190: return 1;
    case 400: case 380: return 2;
    case 800: case 760: return 3;
    default: return -1;
  }
}

uint16_t odr_hz(uint8_t chip, uint8_t code) {
  static const uint16_t NOMINAL[4] = {100, 200, 400, 800};
  static const uint16_t L3GD20[4] = {95, 190, 380, 760};
  return chip == CHIP_L3GD20 ? L3GD20[code & 3] : NOMINAL[code & 3];
}

int8_t fs_code(uint16_t dps) {
  switch (dps) {
    case 245: case 250: return 0b00;
    case 500: return 0b01;
    case 2000: return 0b10;
    default: return -1;
  }
}

uint16_t fs_dps(uint8_t chip, uint8_t code) {
  if (code == 0) return chip == CHIP_L3GD20H ? 245 : 250;
  return code == 1 ? 500 : 2000;
}

float lsb_per_dps(uint8_t code) {
  static const float LSB_PER_DPS[3] = {1000.0f / 8.75f, 1000.0f / 17.5f, 1000.0f / 70.0f};
  return LSB_PER_DPS[code > 2 ? 2 : code];
}

uint8_t ctrl1_value(uint8_t odr_code) { return (uint8_t)(odr_code << 6) | CTRL1_ON; }  // BW = 0b00
uint8_t ctrl4_value(uint8_t fs_code) { return CTRL4_BDU | (uint8_t)(fs_code << 4); }

void decode(const uint8_t raw[6], int16_t out[3]) {
  for (uint8_t i = 0; i < 3; ++i) out[i] = (int16_t)((uint16_t)raw[2 * i] | (uint16_t)raw[2 * i + 1] << 8);
}

bool Gyro::begin(uint16_t odr_hz, uint16_t fs_dps) {
  chip_ = CHIP_NONE;
  for (uint8_t i = 0; i < sizeof ADDRESSES; ++i) {
    uint8_t who;
    if (bus_.read(ADDRESSES[i], WHO_AM_I, &who, 1) != BusStatus::Ok || !is_known_chip(who)) continue;
    addr_ = ADDRESSES[i];
    chip_ = who;
    if (who == CHIP_L3GD20H && bus_.write(addr_, LOW_ODR, 0x00) != BusStatus::Ok) break;
    if (configure(odr_hz, fs_dps) != BusStatus::Ok) break;
    return true;
  }
  chip_ = CHIP_NONE;
  return false;
}

BusStatus Gyro::configure(uint16_t odr_hz, uint16_t fs_dps) {
  int8_t odr = odr_code(odr_hz), fs = fs_code(fs_dps);
  if (odr < 0 || fs < 0) return BusStatus::Other;
  BusStatus st = bus_.write(addr_, CTRL4, ctrl4_value((uint8_t)fs));
  if (st == BusStatus::Ok) st = bus_.write(addr_, CTRL1, ctrl1_value((uint8_t)odr));
  if (st == BusStatus::Ok) {
    odr_code_ = (uint8_t)odr;
    fs_code_ = (uint8_t)fs;
  }
  return st;
}

BusStatus Gyro::read(int16_t out[3]) {
  uint8_t raw[6];
  BusStatus st = bus_.read(addr_, OUT_X_L | AUTO_INCREMENT, raw, 6);
  if (st == BusStatus::Ok) decode(raw, out);
  return st;
}

uint16_t Gyro::odr_hz() const { return present() ? l3g::odr_hz(chip_, odr_code_) : 0; }
uint16_t Gyro::fs_dps() const { return present() ? l3g::fs_dps(chip_, fs_code_) : 0; }
float Gyro::lsb_per_dps() const { return present() ? l3g::lsb_per_dps(fs_code_) : 0.0f; }

}  // namespace l3g
