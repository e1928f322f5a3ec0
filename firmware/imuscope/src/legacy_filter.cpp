#include "legacy_filter.h"

#include <math.h>

namespace legacy {

Quat mul(const Quat& a, const Quat& b) {
  return Quat{a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
              a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
              a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
              a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

Vec3 rotate(const Quat& q, const Vec3& v) {
  Quat r = mul(mul(q, Quat{0, v.x, v.y, v.z}), Quat{q.w, -q.x, -q.y, -q.z});
  return Vec3{r.x, r.y, r.z};
}

Vec3 rotate_back(const Quat& q, const Vec3& v) { return rotate(Quat{q.w, -q.x, -q.y, -q.z}, v); }

Vec3 cross(const Vec3& a, const Vec3& b) {
  return Vec3{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

Quat normalized(const Quat& q) {
  float n = sqrtf(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (n <= 0.0f) return Quat{1, 0, 0, 0};
  return Quat{q.w / n, q.x / n, q.y / n, q.z / n};
}

Vec3 accel_offset(const Vec3& mean, float lsb_per_g) { return Vec3{mean.x, mean.y, mean.z - lsb_per_g}; }

void ComplementaryFilter::update(const Vec3& gyro, const Vec3& accel, float dt) {
  Vec3 w = {gyro.x - bias_.x, gyro.y - bias_.y, gyro.z - bias_.z};
  float n = sqrtf(accel.x * accel.x + accel.y * accel.y + accel.z * accel.z);
  if (n > 0.0f) {
    // Where the estimate puts "down-is-gravity" in the world, and the rotation that would
    // bring it onto +z; expressed in the sensor frame, it nudges the gyro rate.
    Vec3 a_world = rotate(q_, Vec3{accel.x / n, accel.y / n, accel.z / n});
    Vec3 e = rotate_back(q_, cross(a_world, Vec3{0, 0, 1}));
    w.x += kp_ * e.x;
    w.y += kp_ * e.y;
    w.z += kp_ * e.z;
    if (ki_ > 0.0f) {
      bias_.x -= ki_ * e.x * dt;
      bias_.y -= ki_ * e.y * dt;
      bias_.z -= ki_ * e.z * dt;
    }
  }
  Quat dq = mul(q_, Quat{0, w.x, w.y, w.z});  // q' = 1/2 q (0, w)
  float h = 0.5f * dt;
  q_ = normalized(Quat{q_.w + h * dq.w, q_.x + h * dq.x, q_.y + h * dq.y, q_.z + h * dq.z});
}

}  // namespace legacy
