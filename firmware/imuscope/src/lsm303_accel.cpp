#include "lsm303_accel.h"

namespace lsm303a {

using imu::BusStatus;

static const uint16_t ODR_HZ[] = {1, 10, 25, 50, 100, 200, 400, 1344};  // codes 1..8 (0b0001..0b1001 skipping 1620 LP)

int8_t odr_code(uint16_t hz) {
  for (uint8_t i = 0; i < 8; ++i) {
    if (ODR_HZ[i] == hz) return (int8_t)(i == 7 ? 0b1001 : i + 1);  // 0b1000 is low-power only
  }
  return -1;
}

int8_t fs_code(uint16_t g) {
  switch (g) {
    case 2: return 0b00;
    case 4: return 0b01;
    case 8: return 0b10;
    case 16: return 0b11;
    default: return -1;
  }
}

float lsb_per_g(uint8_t fs_code) {
  static const float LSB_PER_G[4] = {1000.0f, 500.0f, 250.0f, 1000.0f / 12.0f};  // 1 2 4 12 mg/LSB
  return LSB_PER_G[fs_code & 3];
}

uint8_t ctrl1_value(uint8_t odr_code) { return (uint8_t)(odr_code << 4) | CTRL1_XYZ_ON; }
uint8_t ctrl4_value(uint8_t fs_code) { return CTRL4_BDU | (uint8_t)(fs_code << 4) | CTRL4_HR; }

void decode(const uint8_t raw[6], int16_t out[3]) {
  for (uint8_t i = 0; i < 3; ++i) {
    int16_t v = (int16_t)((uint16_t)raw[2 * i] | (uint16_t)raw[2 * i + 1] << 8);
    out[i] = (int16_t)(v >> 4);  // arithmetic shift (gcc): keeps the sign
  }
}

bool Accel::begin(uint16_t odr_hz, uint16_t fs_g) {
  present_ = false;
  uint8_t id;
  if (bus_.read(ADDR, WHO_AM_I_A, &id, 1) != BusStatus::Ok) return false;
  if (configure(odr_hz, fs_g) != BusStatus::Ok) return false;
  uint8_t back;
  if (bus_.read(ADDR, CTRL_REG1_A, &back, 1) != BusStatus::Ok) return false;
  if (back != ctrl1_value((uint8_t)odr_code(odr_hz))) return false;  // not an LSM303 accel
  id_ = id;
  present_ = true;
  return true;
}

BusStatus Accel::configure(uint16_t odr_hz, uint16_t fs_g) {
  int8_t odr = odr_code(odr_hz), fs = fs_code(fs_g);
  if (odr < 0 || fs < 0) return BusStatus::Other;
  BusStatus st = bus_.write(ADDR, CTRL_REG4_A, ctrl4_value((uint8_t)fs));
  if (st == BusStatus::Ok) st = bus_.write(ADDR, CTRL_REG1_A, ctrl1_value((uint8_t)odr));
  if (st == BusStatus::Ok) {
    odr_hz_ = odr_hz;
    fs_g_ = fs_g;
  }
  return st;
}

BusStatus Accel::read(int16_t out[3]) {
  uint8_t raw[6];
  BusStatus st = bus_.read(ADDR, OUT_X_L_A | AUTO_INCREMENT, raw, 6);
  if (st == BusStatus::Ok) decode(raw, out);
  return st;
}

float Accel::lsb_per_g() const { return present_ ? lsm303a::lsb_per_g((uint8_t)fs_code(fs_g_)) : 0.0f; }

}  // namespace lsm303a
