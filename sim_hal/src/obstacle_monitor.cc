// Clearance and contacts between obstacles and the team (obstacle_monitor.h).
#include "aclm/sim_hal/obstacle_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace aclm::sim_hal {
namespace {

// Distance from (px, py) to the segment (ax, ay)–(bx, by).
double PointSegment(double px, double py, double ax, double ay, double bx, double by) noexcept {
  const double ux = bx - ax, uy = by - ay;
  const double uu = ux * ux + uy * uy;
  double s = uu > 0.0 ? ((px - ax) * ux + (py - ay) * uy) / uu : 0.0;
  s = std::clamp(s, 0.0, 1.0);
  return std::hypot(px - (ax + s * ux), py - (ay + s * uy));
}

// Twice the signed area of the triangle (a, b, c).
double Cross(double ax, double ay, double bx, double by, double cx, double cy) noexcept {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

// Distance from p to the convex hull of n points (0 inside): inside iff inside a triangle of
// the points (Carathéodory in the plane); outside, the nearest hull point lies on a hull edge
// and every other pair's segment lies inside the hull, so the minimum over all pairs is exact.
double PointHull(double px, double py, const double* x, const double* y, int n) noexcept {
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      for (int c = b + 1; c < n; ++c) {
        const double d1 = Cross(x[a], y[a], x[b], y[b], px, py);
        const double d2 = Cross(x[b], y[b], x[c], y[c], px, py);
        const double d3 = Cross(x[c], y[c], x[a], y[a], px, py);
        const bool neg = d1 < 0.0 || d2 < 0.0 || d3 < 0.0, pos = d1 > 0.0 || d2 > 0.0 || d3 > 0.0;
        if (!(neg && pos)) return 0.0;
      }
    }
  }
  double best = std::numeric_limits<double>::infinity();
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) best = std::min(best, PointSegment(px, py, x[a], y[a], x[b], y[b]));
  }
  return best;
}

// A box (centre p, rotation R row-major, half sizes h): the convex hull of its 8 projected
// corners; the axis inside the footprint reads −r (the box is at least that deep in it).
double BoxClearance(const mjtNum* p, const mjtNum* R, const double* h, double cx, double cy, double r) noexcept {
  double x[8], y[8];
  int k = 0;
  for (const double a : {-1.0, 1.0}) {
    for (const double b : {-1.0, 1.0}) {
      for (const double c : {-1.0, 1.0}) {
        x[k] = p[0] + R[0] * a * h[0] + R[1] * b * h[1] + R[2] * c * h[2];
        y[k] = p[1] + R[3] * a * h[0] + R[4] * b * h[1] + R[5] * c * h[2];
        ++k;
      }
    }
  }
  return PointHull(cx, cy, x, y, 8) - r;
}

}  // namespace

double ObstacleMonitor::GeomClearance(const mjModel* m, const mjData* d, int g, double cx, double cy,
                                      double r) noexcept {
  const mjtNum* p = d->geom_xpos + 3 * g;
  const mjtNum* R = d->geom_xmat + 9 * g;  // row-major, columns are the geom's axes
  const mjtNum* s = m->geom_size + 3 * g;
  switch (m->geom_type[g]) {
    case mjGEOM_SPHERE:
      return std::hypot(p[0] - cx, p[1] - cy) - s[0] - r;
    case mjGEOM_CAPSULE: {
      // Axis = local z.
      const double hx = R[2] * s[1], hy = R[5] * s[1];
      return PointSegment(cx, cy, p[0] - hx, p[1] - hy, p[0] + hx, p[1] + hy) - s[0] - r;
    }
    case mjGEOM_CYLINDER: {
      // Inside both the capsule of its radius and its bounding box (r, r, half-length): the
      // larger of the two clearances is a lower bound, exact on the round side and on the caps.
      const double hx = R[2] * s[1], hy = R[5] * s[1];
      const double capsule = PointSegment(cx, cy, p[0] - hx, p[1] - hy, p[0] + hx, p[1] + hy) - s[0] - r;
      const double half[3] = {s[0], s[0], s[1]};
      return std::max(capsule, BoxClearance(p, R, half, cx, cy, r));
    }
    case mjGEOM_BOX:
      return BoxClearance(p, R, s, cx, cy, r);
    default:
      return std::hypot(p[0] - cx, p[1] - cy) - m->geom_rbound[g] - r;
  }
}

bool ObstacleMonitor::Build(const mjModel* m, const SceneIndex& index, std::size_t periods, std::string* error) {
  robots_ = index.robots;
  bodies_ = robots_ + (index.payload_body >= 0 ? 1 : 0);
  obstacles_ = 0;
  is_obstacle_.assign(static_cast<std::size_t>(m->ngeom), false);
  for (int g = 0; g < m->ngeom; ++g) {
    const char* name = mj_id2name(m, mjOBJ_GEOM, g);
    if (name == nullptr || std::string(name).rfind("obstacle_", 0) != 0) continue;
    if (m->geom_type[g] != mjGEOM_CYLINDER) {
      *error = std::string("geom ") + name + ": obstacles must be cylinders";
      return false;
    }
    if (obstacles_ == kMaxMonitoredObstacles) {
      *error = "more than " + std::to_string(kMaxMonitoredObstacles) + " obstacle geoms";
      return false;
    }
    const auto o = static_cast<std::size_t>(obstacles_++);
    obstacle_geom_[o] = g;
    // Static geoms: the model's pose is the world pose.
    ox_[o] = m->geom_pos[3 * g];
    oy_[o] = m->geom_pos[3 * g + 1];
    orad_[o] = m->geom_size[3 * g];
    is_obstacle_[static_cast<std::size_t>(g)] = true;
  }
  geom_body_.assign(static_cast<std::size_t>(m->ngeom), -1);
  geoms_.clear();
  for (int b = 0; b < bodies_; ++b) {
    body_begin_[static_cast<std::size_t>(b)] = static_cast<int>(geoms_.size());
    for (int g = 0; g < m->ngeom; ++g) {
      if (m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0) continue;
      const int body = m->geom_bodyid[g];
      const bool mine = b < robots_ ? m->body_rootid[body] == index.robot[static_cast<std::size_t>(b)].trunk_body
                                    : body == index.payload_body;
      if (!mine) continue;
      geoms_.push_back(g);
      geom_body_[static_cast<std::size_t>(g)] = b;
    }
    if (static_cast<int>(geoms_.size()) == body_begin_[static_cast<std::size_t>(b)]) {
      *error = b < robots_ ? "robot " + std::to_string(b) + " has no collision geom" : "the payload has no collision geom";
      return false;
    }
  }
  body_begin_[static_cast<std::size_t>(bodies_)] = static_cast<int>(geoms_.size());
  for (auto& row : clear_) row.fill(ObstacleClearance{});
  contact_steps_.fill(0);
  first_contact_t_.fill(std::numeric_limits<double>::quiet_NaN());
  steps_ = 0;
  capacity_ = periods;
  for (std::vector<double>* v : {&series_t_, &series_robots_, &series_payload_}) {
    v->clear();
    v->reserve(periods);
  }
  return true;
}

void ObstacleMonitor::Observe(const mjModel* m, const mjData* d) noexcept {
  ++steps_;
  for (int b = 0; b < bodies_; ++b) {
    const auto bb = static_cast<std::size_t>(b);
    for (int o = 0; o < obstacles_; ++o) {
      const auto oo = static_cast<std::size_t>(o);
      double c = std::numeric_limits<double>::infinity();
      int which = -1;
      for (int k = body_begin_[bb]; k < body_begin_[bb + 1]; ++k) {
        const int g = geoms_[static_cast<std::size_t>(k)];
        const double cg = GeomClearance(m, d, g, ox_[oo], oy_[oo], orad_[oo]);
        if (cg < c) {
          c = cg;
          which = g;
        }
      }
      ObstacleClearance& oc = clear_[bb][oo];
      if (c < oc.min) {
        oc.min = c;
        oc.t_min = d->time;
        oc.geom = which;
      }
      if (b < robots_) {
        period_robots_ = std::min(period_robots_, c);
      } else {
        period_payload_ = std::min(period_payload_, c);
      }
    }
  }
  std::array<bool, kMaxMonitoredBodies> touched{};
  for (int c = 0; c < d->ncon; ++c) {
    const int g1 = d->contact[c].geom1, g2 = d->contact[c].geom2;
    const bool o1 = is_obstacle_[static_cast<std::size_t>(g1)], o2 = is_obstacle_[static_cast<std::size_t>(g2)];
    if (o1 == o2) continue;
    const int b = geom_body_[static_cast<std::size_t>(o1 ? g2 : g1)];
    if (b >= 0) touched[static_cast<std::size_t>(b)] = true;
  }
  for (int b = 0; b < bodies_; ++b) {
    const auto bb = static_cast<std::size_t>(b);
    if (!touched[bb]) continue;
    if (contact_steps_[bb] == 0) first_contact_t_[bb] = d->time;
    ++contact_steps_[bb];
  }
}

void ObstacleMonitor::EndPeriod(double t) noexcept {
  if (series_t_.size() < capacity_) {
    series_t_.push_back(t);  // within the reserved capacity: no allocation
    series_robots_.push_back(period_robots_);
    series_payload_.push_back(has_payload() ? period_payload_ : std::numeric_limits<double>::quiet_NaN());
  }
  period_robots_ = period_payload_ = std::numeric_limits<double>::infinity();
}

}  // namespace aclm::sim_hal
