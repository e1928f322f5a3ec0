// imuscope firmware for an Arduino UNO + Adafruit 9-DOF (LSM303DLHC + L3GD20H family).
// Protocol v1 by default; set IMUSCOPE_LEGACY to 1 in config.h for the thesis-style text mode.
// The work is done in src/: see firmware/README.md for the file layout.
#include "config.h"
#include "src/app.h"

void setup() { app_setup(); }

void loop() { app_loop(); }
