// The tiny I2C bus interface the drivers talk to. The Arduino build implements it with Wire
// (wire_bus.cpp); host tests implement it with a fake register file.
#ifndef IMUSCOPE_BUS_H
#define IMUSCOPE_BUS_H

#include <stdint.h>

namespace imu {

enum class BusStatus : uint8_t {
  Ok = 0,
  AddrNack = 1,   // nobody answered at this address
  DataNack = 2,   // the device refused a byte
  Timeout = 3,    // the bus hung (Wire timeout fired)
  ShortRead = 4,  // fewer bytes came back than asked for
  Other = 5,
};

class I2cBus {
 public:
  // Reads `len` bytes starting at register `reg` (the caller sets any auto-increment bit).
  virtual BusStatus read(uint8_t addr, uint8_t reg, uint8_t* buf, uint8_t len) = 0;
  // Writes one register.
  virtual BusStatus write(uint8_t addr, uint8_t reg, uint8_t value) = 0;

 protected:
  ~I2cBus() {}
};

}  // namespace imu

#endif
