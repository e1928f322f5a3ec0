#ifdef ARDUINO

#include "wire_bus.h"

#include <Wire.h>

namespace imu {

// Wire::endTransmission(): 0 ok, 1 too long, 2 address NACK, 3 data NACK, 4 other, 5 timeout.
static BusStatus from_wire(uint8_t code) {
  switch (code) {
    case 0: return BusStatus::Ok;
    case 2: return BusStatus::AddrNack;
    case 3: return BusStatus::DataNack;
    case 5: return BusStatus::Timeout;
    default: return BusStatus::Other;
  }
}

void WireBus::begin(uint32_t clock_hz, uint32_t timeout_us) {
  Wire.begin();
  Wire.setClock(clock_hz);
  Wire.setWireTimeout(timeout_us, true);  // reset the TWI hardware when it fires
}

BusStatus WireBus::read(uint8_t addr, uint8_t reg, uint8_t* buf, uint8_t len) {
  Wire.clearWireTimeoutFlag();
  Wire.beginTransmission(addr);
  Wire.write(reg);
  BusStatus st = from_wire(Wire.endTransmission(false));  // repeated start
  if (st != BusStatus::Ok) return st;
  uint8_t got = Wire.requestFrom(addr, len);
  if (Wire.getWireTimeoutFlag()) return BusStatus::Timeout;
  if (got != len) {
    while (Wire.available()) Wire.read();
    return got == 0 ? BusStatus::AddrNack : BusStatus::ShortRead;
  }
  for (uint8_t i = 0; i < len; ++i) buf[i] = (uint8_t)Wire.read();
  return BusStatus::Ok;
}

BusStatus WireBus::write(uint8_t addr, uint8_t reg, uint8_t value) {
  Wire.clearWireTimeoutFlag();
  Wire.beginTransmission(addr);
  Wire.write(reg);
  Wire.write(value);
  return from_wire(Wire.endTransmission());
}

}  // namespace imu

#endif
