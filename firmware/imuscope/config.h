// imuscope firmware: compile-time configuration. Edit here (Arduino IDE) or pass -D flags (make).
// Every value can also be changed at run time over the protocol (SET_ODR / SET_FS), except the
// baud rate, the I2C settings and the mode.
#ifndef IMUSCOPE_CONFIG_H
#define IMUSCOPE_CONFIG_H

// 0: protocol v1 (binary COBS frames, see PROTOCOL.md). 1: legacy thesis mode (`w x y z` text lines).
#ifndef IMUSCOPE_LEGACY
#define IMUSCOPE_LEGACY 0
#endif

// Serial rate, bits/s. 115200 works with every UNO; 500000 and 1000000 are exact on a 16 MHz AVR.
#ifndef IMUSCOPE_BAUD
#define IMUSCOPE_BAUD 115200UL
#endif

// I2C: clock in Hz (all three sensors support 400 kHz fast mode) and the Wire timeout in
// microseconds after which a silent bus is abandoned (and the TWI hardware reset).
#ifndef IMUSCOPE_I2C_HZ
#define IMUSCOPE_I2C_HZ 400000UL
#endif
#ifndef IMUSCOPE_I2C_TIMEOUT_US
#define IMUSCOPE_I2C_TIMEOUT_US 3000UL
#endif

// Start streaming SAMPLE frames at boot (1) or wait for a START command (0).
#ifndef IMUSCOPE_AUTOSTART
#define IMUSCOPE_AUTOSTART 1
#endif

// Defaults of the protocol mode. Allowed values are listed in PROTOCOL.md ("SET_ODR", "SET_FS").
#ifndef IMUSCOPE_SAMPLE_RATE_HZ
#define IMUSCOPE_SAMPLE_RATE_HZ 200   // SAMPLE frames per second (1..1000)
#endif
#ifndef IMUSCOPE_ACCEL_ODR_HZ
#define IMUSCOPE_ACCEL_ODR_HZ 400     // 1, 10, 25, 50, 100, 200, 400, 1344
#endif
#ifndef IMUSCOPE_ACCEL_FS_G
#define IMUSCOPE_ACCEL_FS_G 2         // 2, 4, 8, 16
#endif
#ifndef IMUSCOPE_GYRO_ODR_HZ
#define IMUSCOPE_GYRO_ODR_HZ 400      // 100, 200, 400, 800 (the L3GD20 runs 95, 190, 380, 760)
#endif
#ifndef IMUSCOPE_GYRO_FS_DPS
#define IMUSCOPE_GYRO_FS_DPS 245      // 245 (or 250), 500, 2000
#endif
#ifndef IMUSCOPE_MAG_ODR_CHZ
#define IMUSCOPE_MAG_ODR_CHZ 22000    // centi-Hz: 75, 150, 300, 750, 1500, 3000, 7500, 22000
#endif
#ifndef IMUSCOPE_MAG_FS_MGAUSS
#define IMUSCOPE_MAG_FS_MGAUSS 1300   // 1300, 1900, 2500, 4000, 4700, 5600, 8100
#endif

// Legacy mode: filter/print rate and the complementary filter's gains.
#ifndef LEGACY_RATE_HZ
#define LEGACY_RATE_HZ 100
#endif
#ifndef LEGACY_KP
#define LEGACY_KP 1.0f                // rad/s of correction per unit of tilt error
#endif
#ifndef LEGACY_KI
#define LEGACY_KI 0.0f                // gyro bias learning (rad/s per unit error per s); 0 = off
#endif
#ifndef LEGACY_CALIBRATION_SAMPLES
#define LEGACY_CALIBRATION_SAMPLES 100 // at-rest samples averaged at boot (board flat, z up)
#endif
#ifndef LEGACY_DECIMALS
#define LEGACY_DECIMALS 4
#endif

#define IMUSCOPE_FW_MAJOR 1
#define IMUSCOPE_FW_MINOR 0
#define IMUSCOPE_FW_PATCH 0

#endif
