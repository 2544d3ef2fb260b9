#pragma once
// What the robot's own body presses on its skin, predicted from the posture and the orientation:
// the soles carrying its weight (the statics of a rigid robot on equal load cells, shifted by the
// touches the skin reads elsewhere) and the patches lying against another of its links
// (self-contact). The interpreter subtracts it, so only contact nobody predicted is a touch.
// No clock and no I/O: a pure function of its inputs, like the safety rules.
#include <Eigen/Geometry>
#include <span>
#include <utility>
#include <vector>

#include "tbt/robot/description.hpp"

namespace tbt::robot {

// The sensors the robot stands on in its zero posture: facing straight down at the lowest level
// (the soles). The simulator puts a load pad under each; a real robot has its load cells there.
std::vector<int> support_sensors(const Description& description);

// Pairs of links (indices into links()) that can touch each other: not a parent and its child
// (their boxes meet at the joint's housing), and not already within 2 mm in the zero posture.
std::vector<std::pair<int, int>> self_contact_pairs(const Description& description);

struct ExpectedContact {
  std::vector<float> pressure;     // per sensor: the predicted reading, fraction of full scale
  std::vector<bool> support;       // per sensor: a support sensor of a foot on the floor now
                                   // (it may carry nothing: the weight on the foot's others)
  std::vector<bool> self_contact;  // per sensor: its patch lies against another of the links
  double load = 0.0;               // N the soles carry
  Eigen::Vector2d centre_of_pressure = Eigen::Vector2d::Zero();  // gravity-aligned root frame, m
  bool standing = false;  // some support sensor is on the floor and carries the load
};

class ContactModel {
 public:
  explicit ContactModel(const Description& description);

  // `motors`: joint angles in motor order; `up`: the world's up direction in the root link's
  // frame (from the IMU: its accelerometer at rest reads +g along up); `measured`: the skin now,
  // whose readings off the soles are external forces that shift the weight between them.
  // A wrong size is a programming error (std::invalid_argument).
  void predict(std::span<const double> motors, const Eigen::Vector3d& up,
               std::span<const float> measured, ExpectedContact& out) const;

  const std::vector<int>& support() const { return support_; }
  const std::vector<std::pair<int, int>>& pairs() const { return pairs_; }

 private:
  const Description& description_;
  std::vector<int> support_;
  std::vector<bool> is_support_;
  std::vector<std::pair<int, int>> pairs_;
  std::vector<std::vector<int>> partners_;  // per link: the links it can touch
  // Per sensor, in its link's frame: points of the link's surface a skin reading there may come
  // from (the patch and its surroundings, as far as a simulated skin attributes contacts), and
  // their largest distance from the patch centre.
  std::vector<std::vector<Eigen::Vector3d>> reach_points_;
  std::vector<double> reach_radius_;
  std::vector<Eigen::Vector3d> link_sphere_centre_;  // per link, in its frame: bounds its boxes
  std::vector<double> link_sphere_radius_;
};

}  // namespace tbt::robot
