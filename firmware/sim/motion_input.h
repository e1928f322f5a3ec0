// Ground-truth motion for the sensor models: rows `t_s ax ay az gx gy gz mx my mz`
// (s, m/s^2 specific force in the sensor frame, rad/s, uT), whitespace separated, '#' comments.
// Between rows the last row holds; after the end of the input the last row holds for ever.
// Built-in sources: "rest" (flat, z up, still) and "spin:DPS" (constant yaw rate about z).
#ifndef IMUSCOPE_SIM_MOTION_INPUT_H
#define IMUSCOPE_SIM_MOTION_INPUT_H

#include <stdio.h>

typedef struct motion_row {
  double t;
  double a[3], g[3], m[3];
} motion_row_t;

#define MOTION_HISTORY 8192

typedef struct motion {
  FILE *f;              // NULL for built-in sources
  int builtin;          // 0 file, 1 rest, 2 spin
  double spin_dps;
  int eof;
  motion_row_t ring[MOTION_HISTORY];
  unsigned long n;      // rows read so far (ring holds the last MOTION_HISTORY)
  unsigned long line;
  motion_row_t tmp;
} motion_t;

// spec: a file path, "-" for stdin, "rest" or "spin:DPS". Returns 0 on success.
int motion_open(motion_t *mo, const char *spec);
// The row in force at time t (the last row with row.t <= t; the first row for earlier t).
void motion_at(motion_t *mo, double t, motion_row_t *out);
void motion_close(motion_t *mo);

#endif
