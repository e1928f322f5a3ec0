// L3GD20H gyro model (also answers as L3GD20 0xD4 or L3G4200D 0xD3 with --gyro-whoami).
#ifndef IMUSCOPE_SIM_L3GD20H_H
#define IMUSCOPE_SIM_L3GD20H_H

#include "i2c_slave.h"
#include "motion_input.h"

typedef struct l3gd20h {
  i2c_slave_t bus;
  motion_t *motion;
  uint8_t whoami;
  long long last_tick;
  uint32_t conversions;
} l3gd20h_t;

void l3gd20h_init(l3gd20h_t *g, avr_t *avr, motion_t *mo, uint8_t addr7, uint8_t whoami);
double l3gd20h_odr_hz(const l3gd20h_t *g);
double l3gd20h_lsb_per_dps(const l3gd20h_t *g);

#endif
