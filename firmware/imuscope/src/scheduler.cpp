#include "scheduler.h"

namespace imu {

void Scheduler::start(uint32_t now_us, uint16_t rate_hz) {
  rate_hz_ = rate_hz ? rate_hz : 1;
  period_us_ = 1000000UL / rate_hz_;
  rem_ = (uint16_t)(1000000UL % rate_hz_);
  acc_ = 0;
  next_us_ = now_us;
}

void Scheduler::advance() {
  next_us_ += period_us_;
  acc_ += rem_;
  if (acc_ >= rate_hz_) {
    acc_ -= rate_hz_;
    next_us_ += 1;
  }
}

bool Scheduler::due(uint32_t now_us, uint16_t& skipped) {
  skipped = 0;
  if ((int32_t)(now_us - next_us_) < 0) return false;
  advance();
  while ((int32_t)(now_us - next_us_) >= 0) {  // a whole slot already passed: skip it
    advance();
    if (++skipped >= 1000) {  // far behind (a long stall): restart the grid from now
      next_us_ = now_us;
      advance();
      break;
    }
  }
  return true;
}

}  // namespace imu
