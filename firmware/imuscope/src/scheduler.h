// Fixed-rate schedule on a free-running microsecond clock (micros()): no delay(), wrap-safe,
// and exact on average for rates that do not divide 1 000 000 (the remainder is carried).
#ifndef IMUSCOPE_SCHEDULER_H
#define IMUSCOPE_SCHEDULER_H

#include <stdint.h>

namespace imu {

class Scheduler {
 public:
  // First slot is due at `now_us`.
  void start(uint32_t now_us, uint16_t rate_hz);
  // True once per slot. If whole slots were missed, it skips them (no burst to catch up)
  // and reports how many in `skipped`.
  bool due(uint32_t now_us, uint16_t& skipped);
  uint16_t rate_hz() const { return rate_hz_; }

 private:
  void advance();
  uint32_t next_us_ = 0;
  uint32_t period_us_ = 0;  // whole microseconds of 1e6 / rate
  uint16_t rem_ = 0;        // 1e6 % rate, carried Bresenham-style
  uint16_t acc_ = 0;
  uint16_t rate_hz_ = 0;
};

}  // namespace imu

#endif
