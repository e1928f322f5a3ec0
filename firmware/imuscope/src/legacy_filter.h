// Legacy mode's on-board fusion: the quaternion complementary filter the thesis used (after
// Philip Schmidt), written anew with its defects fixed: Hamilton product with a.w*b.z in the
// z term, a tunable proportional gain (and optional integral bias learning), and a calibration
// that moves the accel towards +1 g instead of away from it. Pure functions, host-tested.
#ifndef IMUSCOPE_LEGACY_FILTER_H
#define IMUSCOPE_LEGACY_FILTER_H

#include <stdint.h>

namespace legacy {

struct Vec3 {
  float x, y, z;
};

struct Quat {
  float w, x, y, z;  // rotates sensor-frame vectors into the world frame (z up)
};

Quat mul(const Quat& a, const Quat& b);     // Hamilton product a * b
Vec3 rotate(const Quat& q, const Vec3& v);  // q v q*  (sensor -> world)
Vec3 rotate_back(const Quat& q, const Vec3& v);  // q* v q  (world -> sensor)
Vec3 cross(const Vec3& a, const Vec3& b);
Quat normalized(const Quat& q);

// Zero-rate offsets from at-rest means, in counts. The accel offset is what must be subtracted
// so that a board lying flat reads (0, 0, +1 g): offset = mean - (0, 0, lsb_per_g).
Vec3 accel_offset(const Vec3& mean_counts, float lsb_per_g);

class ComplementaryFilter {
 public:
  ComplementaryFilter(float kp, float ki) : kp_(kp), ki_(ki) {}

  // gyro in rad/s, accel in any unit (only its direction is used), dt in seconds.
  void update(const Vec3& gyro_radps, const Vec3& accel, float dt_s);

  const Quat& q() const { return q_; }
  const Vec3& bias_radps() const { return bias_; }  // learned when ki > 0 (subtracted from the gyro)

 private:
  float kp_, ki_;
  Quat q_ = {1, 0, 0, 0};
  Vec3 bias_ = {0, 0, 0};
};

}  // namespace legacy

#endif
