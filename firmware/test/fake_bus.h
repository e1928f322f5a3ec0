// A fake I2C bus: a register file per address, with the auto-increment rules of the real parts
// and injectable faults (absent = NACK, timeout, short read). Every transaction is logged.
#ifndef IMUSCOPE_TEST_FAKE_BUS_H
#define IMUSCOPE_TEST_FAKE_BUS_H

#include <cstring>
#include <map>
#include <vector>

#include "bus.h"

struct FakeDevice {
  uint8_t regs[128] = {};
  bool always_increment = false;  // LSM303 mag: no auto-increment bit, always on
  uint8_t wrap_at = 0, wrap_to = 0;  // mag: after 0x08 the pointer returns to 0x03
  bool ignore_writes = false;     // a device that ACKs but keeps its registers
  imu::BusStatus fail = imu::BusStatus::Ok;  // returned by every transaction when set
};

class FakeBus : public imu::I2cBus {
 public:
  struct Op {
    bool write;
    uint8_t addr, reg, len;
  };

  FakeDevice& add(uint8_t addr) { return devices[addr]; }
  FakeDevice& accel(uint8_t id = 0x33) {
    FakeDevice& d = add(0x19);
    d.regs[0x0F] = id;
    d.regs[0x20] = 0x07;  // power-on default
    return d;
  }
  FakeDevice& mag() {
    FakeDevice& d = add(0x1E);
    d.always_increment = true;
    d.wrap_at = 0x09;
    d.wrap_to = 0x03;
    d.regs[0x00] = 0x10;
    d.regs[0x01] = 0x20;
    d.regs[0x02] = 0x03;  // sleep
    d.regs[0x0A] = 0x48;
    d.regs[0x0B] = 0x34;
    d.regs[0x0C] = 0x33;
    return d;
  }
  FakeDevice& gyro(uint8_t addr, uint8_t whoami) {
    FakeDevice& d = add(addr);
    d.regs[0x0F] = whoami;
    return d;
  }

  imu::BusStatus read(uint8_t addr, uint8_t reg, uint8_t* buf, uint8_t len) override {
    ops.push_back({false, addr, reg, len});
    if (all_fail != imu::BusStatus::Ok) return all_fail;
    auto it = devices.find(addr);
    if (it == devices.end()) return imu::BusStatus::AddrNack;
    FakeDevice& d = it->second;
    if (d.fail != imu::BusStatus::Ok) return d.fail;
    bool inc = d.always_increment || (reg & 0x80);
    uint8_t p = reg & 0x7F;
    for (uint8_t i = 0; i < len; ++i) {
      buf[i] = d.regs[p];
      if (inc) {
        p = (uint8_t)((p + 1) & 0x7F);
        if (d.wrap_at && p == d.wrap_at) p = d.wrap_to;
      }
    }
    return imu::BusStatus::Ok;
  }

  imu::BusStatus write(uint8_t addr, uint8_t reg, uint8_t value) override {
    ops.push_back({true, addr, reg, 1});
    if (all_fail != imu::BusStatus::Ok) return all_fail;
    auto it = devices.find(addr);
    if (it == devices.end()) return imu::BusStatus::AddrNack;
    FakeDevice& d = it->second;
    if (d.fail != imu::BusStatus::Ok) return d.fail;
    if (!d.ignore_writes) d.regs[reg & 0x7F] = value;
    return imu::BusStatus::Ok;
  }

  size_t count(uint8_t addr) const {
    size_t n = 0;
    for (const Op& op : ops) n += op.addr == addr;
    return n;
  }

  std::map<uint8_t, FakeDevice> devices;
  std::vector<Op> ops;
  imu::BusStatus all_fail = imu::BusStatus::Ok;
};

// Puts x y z counts into a fake sensor's output registers in each chip's own format.
inline void set_accel_counts(FakeDevice& d, int16_t x, int16_t y, int16_t z) {
  int16_t v[3] = {x, y, z};
  for (int i = 0; i < 3; ++i) {
    uint16_t u = (uint16_t)(v[i] * 16);  // left-justified 12 bit
    d.regs[0x28 + 2 * i] = (uint8_t)u;
    d.regs[0x29 + 2 * i] = (uint8_t)(u >> 8);
  }
}
inline void set_gyro_counts(FakeDevice& d, int16_t x, int16_t y, int16_t z) {
  int16_t v[3] = {x, y, z};
  for (int i = 0; i < 3; ++i) {
    d.regs[0x28 + 2 * i] = (uint8_t)v[i];
    d.regs[0x29 + 2 * i] = (uint8_t)((uint16_t)v[i] >> 8);
  }
}
inline void set_mag_counts(FakeDevice& d, int16_t x, int16_t y, int16_t z) {
  int16_t v[3] = {x, z, y};  // on the chip: X Z Y, big-endian
  for (int i = 0; i < 3; ++i) {
    d.regs[0x03 + 2 * i] = (uint8_t)((uint16_t)v[i] >> 8);
    d.regs[0x04 + 2 * i] = (uint8_t)v[i];
  }
}

#endif
