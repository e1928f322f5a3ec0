#include "l3gd20h.h"

#include <math.h>

enum { WHO_AM_I = 0x0F, CTRL1 = 0x20, CTRL4 = 0x23, STATUS = 0x27, OUT_X_L = 0x28, OUT_Z_H = 0x2D,
       LOW_ODR = 0x39 };

double l3gd20h_odr_hz(const l3gd20h_t *g) {
  static const double H[4] = {100, 200, 400, 800}, H_LOW[4] = {12.5, 25, 50, 50}, D20[4] = {95, 190, 380, 760};
  uint8_t dr = g->bus.regs[CTRL1] >> 6;
  if (g->whoami == 0xD4) return D20[dr];
  if (g->whoami == 0xD7 && (g->bus.regs[LOW_ODR] & 1)) return H_LOW[dr];
  return H[dr];
}

double l3gd20h_lsb_per_dps(const l3gd20h_t *g) {
  static const double LSB[4] = {1000.0 / 8.75, 1000.0 / 17.5, 1000.0 / 70.0, 1000.0 / 70.0};
  return LSB[(g->bus.regs[CTRL4] >> 4) & 3];
}

static void convert(l3gd20h_t *g, long long tick, double odr) {
  motion_row_t r;
  motion_at(g->motion, (double)tick / odr, &r);
  double lsb = l3gd20h_lsb_per_dps(g);
  int ble = (g->bus.regs[CTRL4] & 0x40) != 0;
  for (int i = 0; i < 3; ++i) {
    long c = lround(r.g[i] * 180.0 / M_PI * lsb);
    if (c < -32768) c = -32768;
    if (c > 32767) c = 32767;
    uint16_t v = (uint16_t)(int16_t)c;
    g->bus.regs[OUT_X_L + 2 * i + ble] = v & 0xFF;
    g->bus.regs[OUT_X_L + 2 * i + !ble] = v >> 8;
  }
  uint8_t st = g->bus.regs[STATUS];
  if (st & 0x08) st |= 0x80;  // ZYXOR
  g->bus.regs[STATUS] = st | 0x0F;
  g->conversions++;
}

static void on_start(i2c_slave_t *s) {
  l3gd20h_t *g = (l3gd20h_t *)s->ctx;
  if (!(s->regs[CTRL1] & 0x08)) return;  // PD = 0: power down
  double odr = l3gd20h_odr_hz(g);
  long long tick = (long long)floor(sim_time_s(s->avr) * odr);
  if (tick != g->last_tick) { g->last_tick = tick; convert(g, tick, odr); }
}

static void on_write(i2c_slave_t *s, uint8_t reg, uint8_t v) {
  l3gd20h_t *g = (l3gd20h_t *)s->ctx;
  if ((reg >= 0x20 && reg <= 0x25) || reg == 0x2E || reg == 0x30 || (reg >= 0x32 && reg <= 0x38) ||
      (reg == LOW_ODR && g->whoami == 0xD7))
    s->regs[reg] = v;
}

static uint8_t on_read(i2c_slave_t *s, uint8_t reg) {
  uint8_t v = s->regs[reg];
  if (reg == OUT_Z_H) s->regs[STATUS] = 0;
  return v;
}

static uint8_t next(i2c_slave_t *s, uint8_t reg) { return s->autoinc ? (uint8_t)((reg + 1) & 0x7F) : reg; }

static const i2c_slave_ops_t OPS = {on_start, on_write, on_read, next};

void l3gd20h_init(l3gd20h_t *g, avr_t *avr, motion_t *mo, uint8_t addr7, uint8_t whoami) {
  i2c_slave_init(&g->bus, avr, "l3gd20h", addr7, 0x80, &OPS, g);
  g->motion = mo;
  g->whoami = whoami;
  g->last_tick = -1;
  g->bus.regs[WHO_AM_I] = whoami;
  g->bus.regs[CTRL1] = 0x07;  // reset: power down, XYZ enabled
}
