#include "lsm303.h"

#include <math.h>

#define G0 9.80665

enum { CTRL_REG1_A = 0x20, CTRL_REG4_A = 0x23, STATUS_REG_A = 0x27, OUT_X_L_A = 0x28, OUT_Z_H_A = 0x2D,
       WHO_AM_I_A = 0x0F };
enum { CRA_REG_M = 0x00, CRB_REG_M = 0x01, MR_REG_M = 0x02, OUT_X_H_M = 0x03, OUT_Y_L_M = 0x08,
       SR_REG_M = 0x09, IRA_REG_M = 0x0A, IRB_REG_M = 0x0B, IRC_REG_M = 0x0C };

static int clampi(long v, long lo, long hi) { return (int)(v < lo ? lo : v > hi ? hi : v); }

// ---------------- accelerometer ----------------

double lsm303_accel_odr_hz(const lsm303_accel_t *a) {
  static const double ODR[16] = {0, 1, 10, 25, 50, 100, 200, 400, 1620, 1344, 0, 0, 0, 0, 0, 0};
  uint8_t c1 = a->bus.regs[CTRL_REG1_A];
  if (c1 >> 4 == 9 && (c1 & 0x08)) return 5376;  // low-power 5.376 kHz
  return ODR[c1 >> 4];
}

double lsm303_accel_lsb_per_g(const lsm303_accel_t *a) {
  static const double LSB[4] = {1000.0, 500.0, 250.0, 1000.0 / 12.0};  // 1, 2, 4, 12 mg/LSB (12-bit)
  return LSB[(a->bus.regs[CTRL_REG4_A] >> 4) & 3];
}

static void accel_convert(lsm303_accel_t *a, long long tick, double odr) {
  motion_row_t r;
  motion_at(a->motion, (double)tick / odr, &r);
  double lsb = lsm303_accel_lsb_per_g(a);
  uint8_t *o = a->bus.regs + OUT_X_L_A;
  for (int i = 0; i < 3; ++i) {
    int c = clampi(lround(r.a[i] / G0 * lsb), -2048, 2047);
    a->counts[i] = (int16_t)c;
    uint16_t v = (uint16_t)(int16_t)(c * 16);  // left-justified 12 bit
    if (a->bus.regs[CTRL_REG4_A] & 0x40) { o[2 * i] = v >> 8; o[2 * i + 1] = v & 0xFF; }  // BLE
    else { o[2 * i] = v & 0xFF; o[2 * i + 1] = v >> 8; }
  }
  uint8_t st = a->bus.regs[STATUS_REG_A];
  if (st & 0x08) st |= 0x80;  // ZYXOR: previous set not read
  a->bus.regs[STATUS_REG_A] = st | 0x0F;
  a->conversions++;
}

static void accel_start(i2c_slave_t *s) {
  lsm303_accel_t *a = (lsm303_accel_t *)s->ctx;
  double odr = lsm303_accel_odr_hz(a);
  if (odr <= 0 || !(s->regs[CTRL_REG1_A] & 0x07)) return;  // power down / no axis enabled
  long long tick = (long long)floor(sim_time_s(s->avr) * odr);
  if (tick != a->last_tick) { a->last_tick = tick; accel_convert(a, tick, odr); }
}

static void accel_write(i2c_slave_t *s, uint8_t reg, uint8_t v) {
  if ((reg >= 0x20 && reg <= 0x26) || (reg >= 0x2E && reg <= 0x3F && reg != 0x2F && reg != 0x31 &&
                                       reg != 0x35 && reg != 0x39))
    s->regs[reg] = v;  // control registers; status/output/source registers are read-only
}

static uint8_t accel_read(i2c_slave_t *s, uint8_t reg) {
  uint8_t v = s->regs[reg];
  if (reg == OUT_Z_H_A) s->regs[STATUS_REG_A] = 0;  // the full set has been read
  return v;
}

static uint8_t accel_next(i2c_slave_t *s, uint8_t reg) { return s->autoinc ? (uint8_t)((reg + 1) & 0x7F) : reg; }

static const i2c_slave_ops_t ACCEL_OPS = {accel_start, accel_write, accel_read, accel_next};

void lsm303_accel_init(lsm303_accel_t *a, avr_t *avr, motion_t *mo) {
  i2c_slave_init(&a->bus, avr, "lsm303-accel", 0x19, 0x80, &ACCEL_OPS, a);
  a->motion = mo;
  a->last_tick = -1;
  a->bus.regs[CTRL_REG1_A] = 0x07;  // reset: power down, XYZ enabled
  a->bus.regs[WHO_AM_I_A] = 0x33;   // undocumented on the DLHC; what most parts return
}

// ---------------- magnetometer ----------------

double lsm303_mag_odr_hz(const lsm303_mag_t *m) {
  static const double ODR[8] = {0.75, 1.5, 3.0, 7.5, 15.0, 30.0, 75.0, 220.0};
  return ODR[(m->bus.regs[CRA_REG_M] >> 2) & 7];
}

double lsm303_mag_lsb_per_gauss(const lsm303_mag_t *m, int z) {
  static const double XY[8] = {1100, 1100, 855, 670, 450, 400, 330, 230};  // GN = 0 is not specified: as 1
  static const double Z[8] = {980, 980, 760, 600, 400, 355, 295, 205};
  uint8_t gn = m->bus.regs[CRB_REG_M] >> 5;
  return z ? Z[gn] : XY[gn];
}

static void mag_convert(lsm303_mag_t *m, double t) {
  motion_row_t r;
  motion_at(m->motion, t, &r);
  int16_t c[3];
  for (int i = 0; i < 3; ++i) {
    long v = lround(r.m[i] / 100.0 * lsm303_mag_lsb_per_gauss(m, i == 2));  // uT -> gauss -> counts
    c[i] = (v < -2048 || v > 2047) ? -4096 : (int16_t)v;                   // overflow code
  }
  const int16_t order[3] = {c[0], c[2], c[1]};  // X, Z, Y, big-endian
  for (int i = 0; i < 3; ++i) {
    m->bus.regs[OUT_X_H_M + 2 * i] = (uint8_t)((uint16_t)order[i] >> 8);
    m->bus.regs[OUT_X_H_M + 2 * i + 1] = (uint8_t)((uint16_t)order[i] & 0xFF);
  }
  m->bus.regs[SR_REG_M] |= 0x01;  // DRDY
  m->conversions++;
}

static void mag_start(i2c_slave_t *s) {
  lsm303_mag_t *m = (lsm303_mag_t *)s->ctx;
  uint8_t md = s->regs[MR_REG_M] & 3;
  double t = sim_time_s(s->avr);
  if (md == 1) {  // single conversion, then idle
    if (m->single_pending) { m->single_pending = 0; mag_convert(m, t); s->regs[MR_REG_M] |= 3; }
    return;
  }
  if (md != 0) return;  // sleep
  double odr = lsm303_mag_odr_hz(m);
  long long tick = (long long)floor(t * odr);
  if (tick != m->last_tick) { m->last_tick = tick; mag_convert(m, (double)tick / odr); }
}

static void mag_write(i2c_slave_t *s, uint8_t reg, uint8_t v) {
  lsm303_mag_t *m = (lsm303_mag_t *)s->ctx;
  if (reg > MR_REG_M) return;  // only CRA, CRB, MR are writable
  s->regs[reg] = v;
  if (reg == MR_REG_M && (v & 3) == 1) m->single_pending = 1;
  if (reg == MR_REG_M && (v & 3) == 0) m->last_tick = -1;  // continuous: convert at the next access
}

static uint8_t mag_read(i2c_slave_t *s, uint8_t reg) {
  uint8_t v = s->regs[reg];
  if (reg == OUT_Y_L_M) s->regs[SR_REG_M] &= (uint8_t)~0x01;  // all six output bytes read
  return v;
}

// The mag pointer always increments; after IRC (0x0C) it wraps to 0x00, and after the last output
// byte (0x08) it goes back to 0x03 (so repeated 6-byte reads keep returning X Z Y).
static uint8_t mag_next(i2c_slave_t *s, uint8_t reg) {
  (void)s;
  if (reg == OUT_Y_L_M) return OUT_X_H_M;
  return reg >= IRC_REG_M ? 0 : (uint8_t)(reg + 1);
}

static const i2c_slave_ops_t MAG_OPS = {mag_start, mag_write, mag_read, mag_next};

void lsm303_mag_init(lsm303_mag_t *m, avr_t *avr, motion_t *mo) {
  i2c_slave_init(&m->bus, avr, "lsm303-mag", 0x1E, 0, &MAG_OPS, m);
  m->motion = mo;
  m->last_tick = -1;
  m->bus.regs[CRA_REG_M] = 0x10;  // 15 Hz
  m->bus.regs[CRB_REG_M] = 0x20;  // +-1.3 gauss
  m->bus.regs[MR_REG_M] = 0x03;   // sleep
  m->bus.regs[IRA_REG_M] = 0x48;
  m->bus.regs[IRB_REG_M] = 0x34;
  m->bus.regs[IRC_REG_M] = 0x33;
}
