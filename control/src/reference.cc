#include "aclm/control/reference.h"

#include <algorithm>
#include <cmath>

namespace aclm::control {

namespace {
double Smoothstep(double x) noexcept {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}
double SmoothstepRate(double x) noexcept {
  if (x <= 0.0 || x >= 1.0) return 0.0;
  return 6.0 * x * (1.0 - x);
}
bool PairA(int f) noexcept { return f == 0 || f == 3; }  // LF + RH
}  // namespace

void SimpleReference::Init(const SimpleReferenceSettings& settings, const RobotNominal* robots,
                           int count) noexcept {
  s_ = settings;
  s_.nodes = std::clamp(s_.nodes, 2, kPlanMaxNodes);
  robots_ = std::clamp(count, 0, hal::kMaxRobots);
  const double dn = s_.walk_direction.norm();
  s_.walk_direction = dn > 0.0 ? Eigen::Vector3d(s_.walk_direction / dn) : Eigen::Vector3d::UnitX();
  for (int i = 0; i < robots_; ++i) {
    const std::size_t ii = static_cast<std::size_t>(i);
    nominal_[ii] = robots[i];
    double foot_z = 0.0;
    for (int f = 0; f < hal::kFeet; ++f) {
      offset_[ii][static_cast<std::size_t>(f)] = robots[i].p_foot[static_cast<std::size_t>(f)] - robots[i].p_com;
      foot_z += robots[i].p_foot[static_cast<std::size_t>(f)].z() / hal::kFeet;
    }
    h0_[ii] = robots[i].p_com.z() - foot_z;
    if (s_.symmetric_stance) {
      double ax = 0.0, ay = 0.0;
      for (int f = 0; f < hal::kFeet; ++f) {
        ax += std::abs(offset_[ii][static_cast<std::size_t>(f)].x()) / hal::kFeet;
        ay += std::abs(offset_[ii][static_cast<std::size_t>(f)].y()) / hal::kFeet;
      }
      // Offsets in the robot's heading frame: LF (+,+), RF (+,−), LH (−,+), RH (−,−).
      const double c = std::cos(robots[i].yaw), sn = std::sin(robots[i].yaw);
      for (int f = 0; f < hal::kFeet; ++f) {
        const double bx = (f < 2 ? ax : -ax), by = (f % 2 == 0 ? ay : -ay);
        Eigen::Vector3d& o = offset_[ii][static_cast<std::size_t>(f)];
        o.x() = c * bx - sn * by;
        o.y() = sn * bx + c * by;
      }
    }
    measured_[ii] = false;
    correction_[ii].setZero();
    p_stance_[ii] = robots[i].p_foot;
    h1_[ii] = s_.stand_height > 0.0 ? s_.stand_height : h0_[ii];
  }
  cycle_ = 2.0 * (s_.swing_s + s_.double_support_s);
  t_up1_ = s_.stand_up_s;
  t_trot0_ = t_up1_ + s_.stand_s;
  v_max_ = s_.walk_speed;
  cruise_s_ = 0.0;
  if (!s_.enable_trot) {
    v_max_ = 0.0;
    t_walk0_ = t_walk1_ = t_trot1_ = t_trot0_;
    t_end_ = t_trot0_ + 1.0;
    return;
  }
  t_walk0_ = t_trot0_ + s_.trot_in_place_s;
  if (s_.enable_walk && s_.walk_distance > 0.0 && s_.walk_speed > 0.0) {
    if (v_max_ * s_.ramp_s > s_.walk_distance) v_max_ = s_.walk_distance / s_.ramp_s;
    cruise_s_ = (s_.walk_distance - v_max_ * s_.ramp_s) / v_max_;
    t_walk1_ = t_walk0_ + 2.0 * s_.ramp_s + cruise_s_;
  } else {
    t_walk1_ = t_walk0_;
    v_max_ = 0.0;
  }
  // One more cycle in place after the walk, ending on a cycle boundary.
  const double cycles = std::ceil((t_walk1_ + cycle_ - t_trot0_) / cycle_ - 1e-9);
  t_trot1_ = t_trot0_ + cycles * cycle_;
  t_end_ = t_trot1_ + 1.0;
}

double SimpleReference::Speed(double t) const noexcept {
  if (v_max_ <= 0.0 || t <= t_walk0_ || t >= t_walk1_) return 0.0;
  const double tau = t - t_walk0_;
  if (tau < s_.ramp_s) return v_max_ * tau / s_.ramp_s;
  if (tau < s_.ramp_s + cruise_s_) return v_max_;
  return v_max_ * std::max(0.0, (t_walk1_ - t) / s_.ramp_s);
}

double SimpleReference::Distance(double t) const noexcept {
  if (v_max_ <= 0.0 || t <= t_walk0_) return 0.0;
  const double r = s_.ramp_s;
  if (t >= t_walk1_) return s_.walk_distance;
  const double tau = t - t_walk0_;
  if (tau < r) return 0.5 * v_max_ * tau * tau / r;
  if (tau < r + cruise_s_) return 0.5 * v_max_ * r + v_max_ * (tau - r);
  const double rem = t_walk1_ - t;
  return s_.walk_distance - 0.5 * v_max_ * rem * rem / r;
}

Eigen::Vector3d SimpleReference::Com(int i, double t) const noexcept {
  const std::size_t ii = static_cast<std::size_t>(i);
  const double x = t_up1_ > 0.0 ? t / t_up1_ : 1.0;
  const double h = h0_[ii] + (h1_[ii] - h0_[ii]) * Smoothstep(x);
  Eigen::Vector3d p = nominal_[ii].p_com + s_.walk_direction * Distance(t);
  p.z() = nominal_[ii].p_com.z() - h0_[ii] + h + s_.walk_direction.z() * Distance(t);
  return p;
}

Eigen::Vector3d SimpleReference::ComVelocity(int i, double t) const noexcept {
  const std::size_t ii = static_cast<std::size_t>(i);
  Eigen::Vector3d v = s_.walk_direction * Speed(t);
  if (t_up1_ > 0.0) v.z() += (h1_[ii] - h0_[ii]) * SmoothstepRate(t / t_up1_) / t_up1_;
  return v;
}

bool SimpleReference::InStance(int f, double t) const noexcept {
  if (t < t_trot0_ || t >= t_trot1_) return true;
  const double tau = std::fmod(t - t_trot0_, cycle_);
  const double o = PairA(f) ? 0.0 : s_.swing_s + s_.double_support_s;
  return !(tau >= o && tau < o + s_.swing_s);
}

Eigen::Vector3d SimpleReference::Foothold(int i, int f, double t_td) const noexcept {
  const std::size_t ii = static_cast<std::size_t>(i);
  const double t_mid = t_td + 0.5 * (cycle_ - s_.swing_s);
  Eigen::Vector3d p = Com(i, t_mid) + offset_[ii][static_cast<std::size_t>(f)];
  p.z() = nominal_[ii].p_foot[static_cast<std::size_t>(f)].z() +
          s_.walk_direction.z() * Distance(t_mid);
  return p;
}

void SimpleReference::SetMeasured(int i, double t_now, const Eigen::Vector3d& p_com,
                                  const Eigen::Vector3d& v_com,
                                  const std::array<Eigen::Vector3d, hal::kFeet>& p_foot) noexcept {
  if (i < 0 || i >= robots_) return;
  const std::size_t ii = static_cast<std::size_t>(i);
  measured_[ii] = true;
  Eigen::Vector3d c = s_.k_v * (v_com - ComVelocity(i, t_now)) + s_.k_p * (p_com - Com(i, t_now));
  c.z() = 0.0;
  correction_[ii] = c;
  for (int f = 0; f < hal::kFeet; ++f) {
    if (InStance(f, t_now)) p_stance_[ii][static_cast<std::size_t>(f)] = p_foot[static_cast<std::size_t>(f)];
  }
}

void SimpleReference::Foot(int i, int f, double t, double t_now, Eigen::Vector3d* p,
                           Eigen::Vector3d* v) const noexcept {
  const std::size_t ii = static_cast<std::size_t>(i);
  const std::size_t fi = static_cast<std::size_t>(f);
  v->setZero();
  const Eigen::Vector3d& here = p_stance_[ii][fi];  // where the foot stands (or lifted off)
  if (t < t_trot0_ || t_trot1_ <= t_trot0_) {
    *p = here;
    return;
  }
  const double o = PairA(f) ? 0.0 : s_.swing_s + s_.double_support_s;
  const double te = std::min(t, t_trot1_ - 1e-9);
  const double n_f = std::floor((te - t_trot0_ - o) / cycle_);
  if (n_f < 0.0) {
    *p = here;
    return;
  }
  const double ls = t_trot0_ + o + n_f * cycle_;  // start of the latest swing before t
  const double td = ls + s_.swing_s;
  // Touchdowns after t_now get the feedback correction; earlier ones are where the foot is.
  auto target = [&](double t_td) {
    Eigen::Vector3d q = Foothold(i, f, t_td);
    if (measured_[ii]) q += correction_[ii];
    return q;
  };
  if (t >= td || t >= t_trot1_) {
    *p = td <= t_now ? here : target(td);
    return;
  }
  const Eigen::Vector3d p0 = ls <= t_now ? here : (n_f < 1.0 ? here : target(ls - cycle_ + s_.swing_s));
  const Eigen::Vector3d p1 = target(td);
  const double phi = (t - ls) / s_.swing_s;
  const double sp = phi * phi * (3.0 - 2.0 * phi);
  const double dsp = 6.0 * phi * (1.0 - phi) / s_.swing_s;
  const double b = 16.0 * phi * phi * (1.0 - phi) * (1.0 - phi);
  const double db = 32.0 * phi * (1.0 - phi) * (1.0 - 2.0 * phi) / s_.swing_s;
  *p = p0 + (p1 - p0) * sp;
  p->z() += s_.swing_apex * b;
  *v = (p1 - p0) * dsp;
  v->z() += s_.swing_apex * db;
}

void SimpleReference::Fill(double t_now, std::int64_t stamp_ns, Plan* plan) const noexcept {
  plan->stamp_ns = stamp_ns;
  plan->t0 = t_now;
  plan->nodes = s_.nodes;
  plan->robots = robots_;
  for (int k = 0; k < s_.nodes; ++k) plan->t[static_cast<std::size_t>(k)] = t_now + k * s_.node_dt;
  for (int i = 0; i < robots_; ++i) {
    const std::size_t ii = static_cast<std::size_t>(i);
    RobotPlan& rp = plan->robot[ii];
    rp.hand_task = s_.hand_task;
    rp.q_gripper = nominal_[ii].q_gripper;
    for (int k = 0; k < s_.nodes; ++k) {
      const std::size_t kk = static_cast<std::size_t>(k);
      const double t = plan->t[kk];
      Eigen::Matrix<double, kRobotStateDim, 1>& x = rp.x[kk];
      Eigen::Matrix<double, kRobotInputDim, 1>& u = rp.u[kk];
      const Eigen::Vector3d com = Com(i, t);
      x.segment<3>(0) = com;
      x.segment<3>(3) = ComVelocity(i, t);
      x.segment<3>(6) = Eigen::Vector3d(nominal_[ii].yaw, 0.0, 0.0);
      x.segment<3>(9).setZero();
      u.setZero();
      int ns = 0;
      for (int f = 0; f < hal::kFeet; ++f) {
        const bool st = InStance(f, t);
        rp.contact[kk][static_cast<std::size_t>(f)] = st;
        ns += st ? 1 : 0;
      }
      const double fz = (s_.mass * s_.gravity + s_.payload_share) / std::max(ns, 1);
      for (int f = 0; f < hal::kFeet; ++f) {
        Eigen::Vector3d p, v;
        Foot(i, f, t, t_now, &p, &v);
        x.segment<3>(12 + 3 * f) = p;
        u.segment<3>(12 + 3 * f) = v;
        if (rp.contact[kk][static_cast<std::size_t>(f)]) u(3 * f + 2) = fz;
      }
      u(26) = -s_.payload_share;  // the handle pulls the hand down (wrench ON the robot)
      rp.p_hand[kk] = nominal_[ii].p_hand + (com - nominal_[ii].p_com);
      rp.R_hand[kk] = nominal_[ii].R_hand;
    }
  }
}

}  // namespace aclm::control
