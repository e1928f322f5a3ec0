// Sketch glue for the legacy mode (IMUSCOPE_LEGACY 1): the thesis's behaviour, rebuilt.
// Calibrates at rest, fuses accel + gyro on the board and prints one `w x y z` line per sample
// (CRLF, LEGACY_DECIMALS decimals) on a fixed micros() schedule. No magnetometer (as in the thesis).
#include "../config.h"

#if defined(ARDUINO) && IMUSCOPE_LEGACY

#include <Arduino.h>

#include "app.h"
#include "l3g_gyro.h"
#include "legacy_filter.h"
#include "lsm303_accel.h"
#include "scheduler.h"
#include "wire_bus.h"

namespace {

const float DEG_TO_RAD_F = 0.017453292519943295f;
const uint8_t LINE_MAX = 4 * (LEGACY_DECIMALS + 4) + 2;  // "-0.1234 " x4 + CRLF

imu::WireBus bus;
lsm303a::Accel accel(bus);
l3g::Gyro gyro(bus);
imu::Scheduler sched;
legacy::ComplementaryFilter filter(LEGACY_KP, LEGACY_KI);
legacy::Vec3 accel_off = {0, 0, 0}, gyro_off = {0, 0, 0};
uint32_t last_us = 0;

bool read_both(int16_t a[3], int16_t g[3]) {
  return accel.read(a) == imu::BusStatus::Ok && gyro.read(g) == imu::BusStatus::Ok;
}

void calibrate() {
  float sa[3] = {0, 0, 0}, sg[3] = {0, 0, 0};
  uint16_t n = 0, tries = 0, skipped;
  sched.start(micros(), LEGACY_RATE_HZ);
  while (n < LEGACY_CALIBRATION_SAMPLES && tries < 2 * LEGACY_CALIBRATION_SAMPLES) {
    if (!sched.due(micros(), skipped)) continue;
    ++tries;
    int16_t a[3], g[3];
    if (!read_both(a, g)) continue;
    for (uint8_t i = 0; i < 3; ++i) {
      sa[i] += a[i];
      sg[i] += g[i];
    }
    ++n;
  }
  if (n == 0) return;
  accel_off = legacy::accel_offset(legacy::Vec3{sa[0] / n, sa[1] / n, sa[2] / n}, accel.lsb_per_g());
  gyro_off = legacy::Vec3{sg[0] / n, sg[1] / n, sg[2] / n};
}

}  // namespace

void app_setup() {
  Serial.begin(IMUSCOPE_BAUD);
  bus.begin(IMUSCOPE_I2C_HZ, IMUSCOPE_I2C_TIMEOUT_US);
  bool a = accel.begin(IMUSCOPE_ACCEL_ODR_HZ, IMUSCOPE_ACCEL_FS_G);
  bool g = gyro.begin(IMUSCOPE_GYRO_ODR_HZ, IMUSCOPE_GYRO_FS_DPS);
  if (!a || !g) {
    // Comment lines start with '#': a reader of `w x y z` lines skips them.
    Serial.print(F("# imuscope legacy: "));
    Serial.println(!a ? F("accelerometer not found") : F("gyroscope not found"));
  }
  calibrate();
  sched.start(micros(), LEGACY_RATE_HZ);
  last_us = micros();
}

void app_loop() {
  uint16_t skipped;
  uint32_t now = micros();
  if (!sched.due(now, skipped)) return;
  int16_t a[3], g[3];
  float dt = (now - last_us) * 1e-6f;
  if (!read_both(a, g)) return;  // a failed read: keep the last estimate, try next slot
  last_us = now;
  float to_rad = DEG_TO_RAD_F / gyro.lsb_per_dps();
  legacy::Vec3 w = {(g[0] - gyro_off.x) * to_rad, (g[1] - gyro_off.y) * to_rad, (g[2] - gyro_off.z) * to_rad};
  legacy::Vec3 acc = {a[0] - accel_off.x, a[1] - accel_off.y, a[2] - accel_off.z};
  filter.update(w, acc, dt);
  if (Serial.availableForWrite() < LINE_MAX) return;  // never block the schedule on printing
  const legacy::Quat& q = filter.q();
  Serial.print(q.w, LEGACY_DECIMALS);
  Serial.print(' ');
  Serial.print(q.x, LEGACY_DECIMALS);
  Serial.print(' ');
  Serial.print(q.y, LEGACY_DECIMALS);
  Serial.print(' ');
  Serial.println(q.z, LEGACY_DECIMALS);
}

#endif
