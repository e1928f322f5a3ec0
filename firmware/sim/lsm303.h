// LSM303DLHC models: accelerometer at 0x19, magnetometer at 0x1E (register maps from the 2013 datasheet).
#ifndef IMUSCOPE_SIM_LSM303_H
#define IMUSCOPE_SIM_LSM303_H

#include "i2c_slave.h"
#include "motion_input.h"

typedef struct lsm303_accel {
  i2c_slave_t bus;
  motion_t *motion;
  long long last_tick;  // ODR tick of the values in the output registers (-1: none yet)
  int16_t counts[3];    // last conversion, 12-bit counts
  uint32_t conversions;
} lsm303_accel_t;

typedef struct lsm303_mag {
  i2c_slave_t bus;
  motion_t *motion;
  long long last_tick;
  int single_pending;
  uint32_t conversions;
} lsm303_mag_t;

void lsm303_accel_init(lsm303_accel_t *a, avr_t *avr, motion_t *mo);
void lsm303_mag_init(lsm303_mag_t *m, avr_t *avr, motion_t *mo);

// decoders of the current configuration (exposed for reports)
double lsm303_accel_odr_hz(const lsm303_accel_t *a);   // 0 = power down
double lsm303_accel_lsb_per_g(const lsm303_accel_t *a);
double lsm303_mag_odr_hz(const lsm303_mag_t *m);
double lsm303_mag_lsb_per_gauss(const lsm303_mag_t *m, int z);

#endif
