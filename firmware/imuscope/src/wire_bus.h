// I2cBus over Arduino's Wire, with a bus timeout so a hung or silent sensor never blocks the loop.
#ifndef IMUSCOPE_WIRE_BUS_H
#define IMUSCOPE_WIRE_BUS_H

#ifdef ARDUINO

#include "bus.h"

namespace imu {

class WireBus : public I2cBus {
 public:
  void begin(uint32_t clock_hz, uint32_t timeout_us);
  BusStatus read(uint8_t addr, uint8_t reg, uint8_t* buf, uint8_t len) override;
  BusStatus write(uint8_t addr, uint8_t reg, uint8_t value) override;
};

}  // namespace imu

#endif
#endif
