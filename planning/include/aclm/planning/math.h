#pragma once
// Small fixed-size math shared by the planning models (DESIGN.md "Conventions"):
// ZYX Euler angles stored as θ = [yaw, pitch, roll], R = Rz(yaw)·Ry(pitch)·Rx(roll) maps body
// to world, ω_W = E(θ)·θ̇. The relaxed barrier of DESIGN.md "Conventions".
// Everything here is header-only, allocation-free and inline.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>

namespace aclm::planning {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;

inline Mat3 Skew(const Vec3& v) {
  Mat3 s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

// R(θ) and its partial derivatives with respect to yaw, pitch, roll.
struct RotationZyx {
  Mat3 R;
  Mat3 dR[3];  // dR/dyaw, dR/dpitch, dR/droll
};

inline Mat3 RotZ(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 m;
  m << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return m;
}

// The sines and cosines of θ = [yaw, pitch, roll] and tan(pitch), computed once and shared
// by the rotation, its derivatives and the Euler-rate maps below. Each of those called the
// same libm functions on the same angle, so sharing them changes no result.
struct ZyxTrig {
  double cy, sy;  // yaw
  double cp, sp;  // pitch
  double cr, sr;  // roll
  double tp;      // tan(pitch), as std::tan (not sp / cp)
};

inline ZyxTrig CalcZyxTrig(const Vec3& theta) {
  ZyxTrig t;
  t.cy = std::cos(theta(0));
  t.sy = std::sin(theta(0));
  t.cp = std::cos(theta(1));
  t.sp = std::sin(theta(1));
  t.cr = std::cos(theta(2));
  t.sr = std::sin(theta(2));
  t.tp = std::tan(theta(1));
  return t;
}

// R(θ) in closed form.
inline Mat3 RotationFromZyx(const ZyxTrig& t) {
  const double cy = t.cy, sy = t.sy, cp = t.cp, sp = t.sp, cr = t.cr, sr = t.sr;
  Mat3 r;
  r << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,   //
      -sp, cp * sr, cp * cr;
  return r;
}
inline Mat3 RotationFromZyx(const Vec3& theta) {
  const double cy = std::cos(theta(0)), sy = std::sin(theta(0));
  const double cp = std::cos(theta(1)), sp = std::sin(theta(1));
  const double cr = std::cos(theta(2)), sr = std::sin(theta(2));
  return RotationFromZyx(ZyxTrig{cy, sy, cp, sp, cr, sr, /*tp, unused here=*/0.0});
}

// R = Rz·(Ry·Rx) as the product of the elementary rotations (CalcRotationZyx's R; the closed
// form of RotationFromZyx can differ from it in the last bit).
inline void CalcRotationZyxProduct(const ZyxTrig& t, Mat3* R) {
  Mat3 rz, ry, rx;
  rz << t.cy, -t.sy, 0.0, t.sy, t.cy, 0.0, 0.0, 0.0, 1.0;
  ry << t.cp, 0.0, t.sp, 0.0, 1.0, 0.0, -t.sp, 0.0, t.cp;
  rx << 1.0, 0.0, 0.0, 0.0, t.cr, -t.sr, 0.0, t.sr, t.cr;
  Mat3 ryx;
  ryx.noalias() = ry * rx;
  R->noalias() = rz * ryx;
}

inline void CalcRotationZyx(const ZyxTrig& t, RotationZyx* out) {
  Mat3 rz, ry, rx, drz, dry, drx;
  rz << t.cy, -t.sy, 0.0, t.sy, t.cy, 0.0, 0.0, 0.0, 1.0;
  ry << t.cp, 0.0, t.sp, 0.0, 1.0, 0.0, -t.sp, 0.0, t.cp;
  rx << 1.0, 0.0, 0.0, 0.0, t.cr, -t.sr, 0.0, t.sr, t.cr;
  drz << -t.sy, -t.cy, 0.0, t.cy, -t.sy, 0.0, 0.0, 0.0, 0.0;
  dry << -t.sp, 0.0, t.cp, 0.0, 0.0, 0.0, -t.cp, 0.0, -t.sp;
  drx << 0.0, 0.0, 0.0, 0.0, -t.sr, -t.cr, 0.0, t.cr, -t.sr;
  Mat3 ryx;
  ryx.noalias() = ry * rx;
  out->R.noalias() = rz * ryx;
  out->dR[0].noalias() = drz * ryx;
  Mat3 m;
  m.noalias() = dry * rx;
  out->dR[1].noalias() = rz * m;
  m.noalias() = ry * drx;
  out->dR[2].noalias() = rz * m;
}

inline void CalcRotationZyx(const Vec3& theta, RotationZyx* out) { CalcRotationZyx(CalcZyxTrig(theta), out); }

// θ̇ = E(θ)⁻¹ ω for a world angular velocity ω; singular at pitch = ±π/2 (the orientation
// barriers keep pitch well inside).
inline Vec3 EulerRatesFromOmega(const ZyxTrig& t, const Vec3& w) {
  const double c = t.cy * w.x() + t.sy * w.y();
  const double s = -t.sy * w.x() + t.cy * w.y();
  return Vec3(w.z() + t.tp * c, s, c / t.cp);
}
inline Vec3 EulerRatesFromOmega(const Vec3& theta, const Vec3& w) { return EulerRatesFromOmega(CalcZyxTrig(theta), w); }

// E(θ)⁻¹ as a matrix (rows yaw, pitch, roll rate).
inline Mat3 EulerRateMatrix(const ZyxTrig& t) {
  Mat3 m;
  m << t.tp * t.cy, t.tp * t.sy, 1.0, -t.sy, t.cy, 0.0, t.cy / t.cp, t.sy / t.cp, 0.0;
  return m;
}
inline Mat3 EulerRateMatrix(const Vec3& theta) { return EulerRateMatrix(CalcZyxTrig(theta)); }

// ∂(E(θ)⁻¹ ω)/∂θ at fixed ω (3×3, columns yaw, pitch, roll).
inline Mat3 EulerRatesJacobianAtFixedOmega(const ZyxTrig& t, const Vec3& w) {
  const double cp = t.cp, sp = t.sp, tp = sp / cp;
  const double c = t.cy * w.x() + t.sy * w.y();
  const double s = -t.sy * w.x() + t.cy * w.y();
  Mat3 j;
  j << tp * s, c / (cp * cp), 0.0,  //
      -c, 0.0, 0.0,                 //
      s / cp, c * sp / (cp * cp), 0.0;
  return j;
}
inline Mat3 EulerRatesJacobianAtFixedOmega(const Vec3& theta, const Vec3& w) {
  return EulerRatesJacobianAtFixedOmega(CalcZyxTrig(theta), w);
}

// Rigid-body attitude kinematics from angular momentum: θ̇ = E⁻¹ R I⁻¹ Rᵀ l, with I the
// body-frame inertia about the CoM, for the rotation `rot` of θ (CalcRotationZyx of `t`).
// Returns θ̇ and, when the pointers are non-null, the Jacobians ∂θ̇/∂θ (T_theta) and ∂θ̇/∂l
// (T_l); without them only rot.R is read.
inline Vec3 CalcEulerRatesFromMomentum(const RotationZyx& rot, const ZyxTrig& t, const Vec3& l,
                                       const Mat3& inertia_inv_B, Mat3* T_theta, Mat3* T_l) {
  const Vec3 l_B = rot.R.transpose() * l;
  const Vec3 w_B = inertia_inv_B * l_B;
  const Vec3 w = rot.R * w_B;
  const Vec3 rates = EulerRatesFromOmega(t, w);
  if (T_theta != nullptr || T_l != nullptr) {
    const Mat3 e_inv = EulerRateMatrix(t);
    if (T_l != nullptr) {
      Mat3 ri;
      ri.noalias() = rot.R * inertia_inv_B;
      Mat3 w_l;
      w_l.noalias() = ri * rot.R.transpose();
      T_l->noalias() = e_inv * w_l;
    }
    if (T_theta != nullptr) {
      Mat3 dw;
      for (int a = 0; a < 3; ++a) {
        const Vec3 dl_B = rot.dR[a].transpose() * l;
        dw.col(a) = rot.dR[a] * w_B + rot.R * (inertia_inv_B * dl_B);
      }
      T_theta->noalias() = e_inv * dw;
      *T_theta += EulerRatesJacobianAtFixedOmega(t, w);
    }
  }
  return rates;
}

// The same from θ; without Jacobians the derivatives of R are not formed.
inline Vec3 CalcEulerRatesFromMomentum(const Vec3& theta, const Vec3& l, const Mat3& inertia_inv_B, Mat3* T_theta,
                                       Mat3* T_l) {
  const ZyxTrig t = CalcZyxTrig(theta);
  RotationZyx rot;
  if (T_theta != nullptr || T_l != nullptr) {
    CalcRotationZyx(t, &rot);
  } else {
    CalcRotationZyxProduct(t, &rot.R);
  }
  return CalcEulerRatesFromMomentum(rot, t, l, inertia_inv_B, T_theta, T_l);
}

// Relaxed log barrier (DESIGN.md "Conventions"): B(h) = −μ ln h for h > δ, else the C²
// quadratic extension μ/2·[((h − 2δ)/δ)² − 1] − μ ln δ. Value, first and second derivative.
struct BarrierParams {
  double mu = 0.1;     // barrier.mu
  double delta = 5.0;  // barrier.delta
};

struct BarrierValue {
  double value;
  double d1;
  double d2;
};

inline BarrierValue RelaxedBarrier(double h, const BarrierParams& p) {
  if (h > p.delta) {
    return {-p.mu * std::log(h), -p.mu / h, p.mu / (h * h)};
  }
  const double z = (h - 2.0 * p.delta) / p.delta;
  return {0.5 * p.mu * (z * z - 1.0) - p.mu * std::log(p.delta), p.mu * (h - 2.0 * p.delta) / (p.delta * p.delta),
          p.mu / (p.delta * p.delta)};
}

inline double RelaxedBarrierValue(double h, const BarrierParams& p) {
  if (h > p.delta) return -p.mu * std::log(h);
  const double z = (h - 2.0 * p.delta) / p.delta;
  return 0.5 * p.mu * (z * z - 1.0) - p.mu * std::log(p.delta);
}

}  // namespace aclm::planning
