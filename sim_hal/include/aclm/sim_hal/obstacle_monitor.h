#pragma once
// ObstacleMonitor: clearance and contacts between the scene's obstacle cylinders (geoms
// "obstacle_<k>", scene_builder.h) and each robot and the payload, from MuJoCo's geometry
// (not the planner's spheres), for `aclm experiment obstacles` (docs/results/obstacles.md).
//
// MuJoCo 2.2 has no mj_geomDistance, so the clearance is computed here from the geoms'
// world poses and sizes: the obstacles are vertical cylinders taller than anything near
// them, so the clearance of a geom is the horizontal distance from the obstacle's axis to
// the geom's projection on the ground plane, minus the obstacle's radius:
//   sphere   exact (projected centre, radius);
//   capsule  exact (projected segment, radius);
//   box      exact (convex hull of the 8 projected corners);
//   cylinder a lower bound: the larger of the clearances of the capsule of its radius and of
//            its bounding box, both of which contain it (exact off its round side and off
//            its caps, at most (√2 − 1) r short near a rim);
//   other    a lower bound (the geom's bounding sphere, geom_rbound).
// Only collision geoms count (contype or conaffinity non-zero). A negative clearance is a
// penetration depth lower bound (a geom's centre inside the obstacle reads −radius).
// Contacts: every MuJoCo contact between an obstacle geom and a monitored geom.
//
// Allocation: Build() allocates; Observe() never allocates, locks or throws (stepper thread,
// called after every physics step through SimWorld's step observer).

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "aclm/hal/types.h"
#include "aclm/sim_hal/scene_builder.h"

namespace aclm::sim_hal {

inline constexpr int kMaxMonitoredObstacles = 16;
// Monitored bodies: robot 0 … R−1, then the payload (index R) when the scene has one.
inline constexpr int kMaxMonitoredBodies = hal::kMaxRobots + 1;

struct ObstacleClearance {
  double min = std::numeric_limits<double>::infinity();  // m, smallest over the run
  double t_min = 0.0;                                     // s, when
  int geom = -1;                                          // which geom
};

class ObstacleMonitor {
 public:
  // Finds the obstacle geoms and assigns every collision geom of robot i's subtree and of the
  // payload body to its monitored body. `periods` sizes the per-control-period series (the
  // run's length; later periods are not recorded). False and *error on a bad scene.
  bool Build(const mjModel* m, const SceneIndex& index, std::size_t periods, std::string* error);

  int obstacles() const noexcept { return obstacles_; }
  int bodies() const noexcept { return bodies_; }  // robots (+ 1 with a payload)
  int robots() const noexcept { return robots_; }
  bool has_payload() const noexcept { return bodies_ > robots_; }

  // One physics step: clearance of every monitored body to every obstacle, contacts.
  void Observe(const mjModel* m, const mjData* d) noexcept;
  // End of a control period at run time t: appends the period's smallest clearance of the
  // robots and of the payload (NaN without one) to the series.
  void EndPeriod(double t) noexcept;

  // Over the run so far.
  const ObstacleClearance& clearance(int body, int obstacle) const noexcept {
    return clear_[static_cast<std::size_t>(body)][static_cast<std::size_t>(obstacle)];
  }
  std::int64_t contact_steps(int body) const noexcept { return contact_steps_[static_cast<std::size_t>(body)]; }
  double first_contact_t(int body) const noexcept { return first_contact_t_[static_cast<std::size_t>(body)]; }
  std::int64_t steps() const noexcept { return steps_; }

  // Per control period (EndPeriod), in time order.
  const std::vector<double>& series_t() const noexcept { return series_t_; }
  const std::vector<double>& series_robots() const noexcept { return series_robots_; }
  const std::vector<double>& series_payload() const noexcept { return series_payload_; }

  // The clearance of geom g to a vertical cylinder of radius r about (cx, cy) (the rules above).
  static double GeomClearance(const mjModel* m, const mjData* d, int g, double cx, double cy, double r) noexcept;

 private:
  int robots_ = 0, bodies_ = 0, obstacles_ = 0;
  std::array<int, kMaxMonitoredObstacles> obstacle_geom_{};
  std::array<double, kMaxMonitoredObstacles> ox_{}, oy_{}, orad_{};
  std::vector<int> geoms_;        // monitored geoms, grouped by body
  std::vector<int> geom_body_;    // (ngeom) monitored body of each geom, −1: none
  std::vector<bool> is_obstacle_; // (ngeom)
  std::array<int, kMaxMonitoredBodies + 1> body_begin_{};  // geoms_[body_begin_[b] .. body_begin_[b+1])
  std::array<std::array<ObstacleClearance, kMaxMonitoredObstacles>, kMaxMonitoredBodies> clear_{};
  std::array<std::int64_t, kMaxMonitoredBodies> contact_steps_{};
  std::array<double, kMaxMonitoredBodies> first_contact_t_{};
  std::int64_t steps_ = 0;
  double period_robots_ = std::numeric_limits<double>::infinity();
  double period_payload_ = std::numeric_limits<double>::infinity();
  std::size_t capacity_ = 0;
  std::vector<double> series_t_, series_robots_, series_payload_;
};

}  // namespace aclm::sim_hal
