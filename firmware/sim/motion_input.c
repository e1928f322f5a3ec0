#include "motion_input.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define G0 9.80665
static const double B_WORLD[3] = {0.0, 25.0, -43.30127};  // 50 uT, 60 deg inclination, ENU, north = +y

static void rest_row(double t, double yaw, double rate, motion_row_t *r) {
  double c = cos(yaw), s = sin(yaw);
  r->t = t;
  r->a[0] = 0; r->a[1] = 0; r->a[2] = G0;
  r->g[0] = 0; r->g[1] = 0; r->g[2] = rate;
  // sensor frame = world rotated by yaw about z: v_sensor = Rz(yaw)^T v_world
  r->m[0] = c * B_WORLD[0] + s * B_WORLD[1];
  r->m[1] = -s * B_WORLD[0] + c * B_WORLD[1];
  r->m[2] = B_WORLD[2];
}

int motion_open(motion_t *mo, const char *spec) {
  memset(mo, 0, sizeof *mo);
  if (!spec || !strcmp(spec, "rest")) { mo->builtin = 1; return 0; }
  if (!strncmp(spec, "spin:", 5)) { mo->builtin = 2; mo->spin_dps = atof(spec + 5); return 0; }
  mo->f = strcmp(spec, "-") ? fopen(spec, "r") : stdin;
  return mo->f ? 0 : -1;
}

// Reads one more row into the ring; returns 0 at end of input.
static int read_row(motion_t *mo) {
  char buf[1024];
  while (!mo->eof) {
    if (!fgets(buf, sizeof buf, mo->f)) { mo->eof = 1; break; }
    mo->line++;
    char *p = buf;
    while (*p == ' ' || *p == '\t') p++;
    if (*p == '#' || *p == '\n' || *p == '\r' || !*p) continue;
    motion_row_t r;
    double *v[10] = {&r.t, &r.a[0], &r.a[1], &r.a[2], &r.g[0], &r.g[1], &r.g[2], &r.m[0], &r.m[1], &r.m[2]};
    int ok = 1;
    for (int i = 0; i < 10; ++i) {
      char *end;
      *v[i] = strtod(p, &end);
      if (end == p) { ok = 0; break; }
      p = end;
    }
    if (!ok) { fprintf(stderr, "motion: line %lu: need 10 numbers, skipped\n", mo->line); continue; }
    mo->ring[mo->n % MOTION_HISTORY] = r;
    mo->n++;
    return 1;
  }
  return 0;
}

void motion_at(motion_t *mo, double t, motion_row_t *out) {
  if (mo->builtin == 1) { rest_row(t, 0, 0, out); return; }
  if (mo->builtin == 2) {
    double rate = mo->spin_dps * M_PI / 180.0;
    rest_row(t, rate * t, rate, out);
    return;
  }
  // read ahead until a row after t is known (or the input ends)
  while (!mo->eof && (mo->n == 0 || mo->ring[(mo->n - 1) % MOTION_HISTORY].t <= t)) read_row(mo);
  if (mo->n == 0) { rest_row(t, 0, 0, out); return; }
  unsigned long lo = mo->n > MOTION_HISTORY ? mo->n - MOTION_HISTORY : 0, hi = mo->n;  // search [lo, hi)
  if (mo->ring[lo % MOTION_HISTORY].t > t) { *out = mo->ring[lo % MOTION_HISTORY]; return; }
  while (hi - lo > 1) {  // invariant: ring[lo].t <= t
    unsigned long mid = lo + (hi - lo) / 2;
    if (mo->ring[mid % MOTION_HISTORY].t <= t) lo = mid; else hi = mid;
  }
  *out = mo->ring[lo % MOTION_HISTORY];
}

void motion_close(motion_t *mo) {
  if (mo->f && mo->f != stdin) fclose(mo->f);
  mo->f = NULL;
}
