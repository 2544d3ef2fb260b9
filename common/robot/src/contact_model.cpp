#include "tbt/robot/contact_model.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tbt::robot {
namespace {

constexpr double kGravity = 9.81;
constexpr double kFloorBand = 0.003;  // m: support sensors this close to the lowest one touch
constexpr double kSelfReach = 0.004;  // m: a surface this close to another link's box touches it
// A reading on a patch may come from contact this far past its edge: a box touching another at
// its edge presses there, and a skin (the simulator's included) feels it on the nearest patch.
constexpr double kPatchReach = 0.015;
constexpr int kReachGrid = 5;  // sample points per side of the patch grown by kPatchReach
constexpr double kZeroPostureGap = 0.002;

// Distance from a point to a box (its frame and full edge lengths), 0 inside.
double box_distance(const Eigen::Isometry3d& box_frame, const Eigen::Vector3d& size,
                    const Eigen::Vector3d& point) {
  const Eigen::Vector3d local = box_frame.inverse() * point;
  const Eigen::Vector3d half = size / 2.0;
  const Eigen::Vector3d out = (local.cwiseAbs() - half).cwiseMax(0.0);
  return out.norm();
}

// Smallest distance between two boxes, sampled at one box's corners, edge midpoints and face
// centres against the other (both ways): enough to tell "touching" from "a few mm apart".
double boxes_distance(const Eigen::Isometry3d& fa, const Eigen::Vector3d& sa,
                      const Eigen::Isometry3d& fb, const Eigen::Vector3d& sb) {
  double best = 1e9;
  auto sample = [&](const Eigen::Isometry3d& f, const Eigen::Vector3d& s,
                    const Eigen::Isometry3d& other, const Eigen::Vector3d& os) {
    for (int x = -1; x <= 1; ++x) {
      for (int y = -1; y <= 1; ++y) {
        for (int z = -1; z <= 1; ++z) {
          const Eigen::Vector3d p =
              f * Eigen::Vector3d(x * s.x() / 2, y * s.y() / 2, z * s.z() / 2);
          best = std::min(best, box_distance(other, os, p));
        }
      }
    }
  };
  sample(fa, sa, fb, sb);
  sample(fb, sb, fa, sa);
  return best;
}

}  // namespace

std::vector<int> support_sensors(const Description& d) {
  const auto poses = d.forward_kinematics();
  const double floor = -d.standing_height();
  std::vector<int> pads;
  for (const auto& s : d.sensors()) {
    const Eigen::Vector3d c = poses[s.link] * s.centre;
    const Eigen::Vector3d n = poses[s.link].linear() * s.normal;
    if (n.z() < -0.99 && std::abs(c.z() - floor) < 0.002) pads.push_back(s.id);
  }
  return pads;
}

std::vector<std::pair<int, int>> self_contact_pairs(const Description& d) {
  const auto poses = d.forward_kinematics();
  const auto& links = d.links();
  std::vector<std::pair<int, int>> pairs;
  for (int a = 0; a < static_cast<int>(links.size()); ++a) {
    for (int b = a + 1; b < static_cast<int>(links.size()); ++b) {
      if (links[a].collision.empty() || links[b].collision.empty()) continue;
      const auto parent = [&](int l) {
        return links[l].parent_joint < 0 ? -1 : d.joints()[links[l].parent_joint].parent_link;
      };
      if (parent(a) == b || parent(b) == a) continue;
      double gap = 1e9;
      for (const auto& ba : links[a].collision) {
        for (const auto& bb : links[b].collision) {
          gap = std::min(
              gap, boxes_distance(poses[a] * ba.origin, ba.size, poses[b] * bb.origin, bb.size));
        }
      }
      if (gap >= kZeroPostureGap) pairs.emplace_back(a, b);
    }
  }
  return pairs;
}

ContactModel::ContactModel(const Description& description)
    : description_(description),
      support_(support_sensors(description)),
      is_support_(description.sensor_count(), false),
      pairs_(self_contact_pairs(description)),
      partners_(description.links().size()) {
  for (int s : support_) is_support_[s] = true;
  for (auto [a, b] : pairs_) {
    partners_[a].push_back(b);
    partners_[b].push_back(a);
  }
  // Bounding spheres of the links' boxes (about the boxes' mean centre).
  link_sphere_centre_.assign(description.links().size(), Eigen::Vector3d::Zero());
  link_sphere_radius_.assign(description.links().size(), 0.0);
  for (std::size_t l = 0; l < description.links().size(); ++l) {
    const auto& boxes = description.links()[l].collision;
    if (boxes.empty()) continue;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& box : boxes) c += box.origin.translation();
    c /= static_cast<double>(boxes.size());
    double r = 0.0;
    for (const auto& box : boxes) {
      r = std::max(r, (box.origin.translation() - c).norm() + box.size.norm() / 2.0);
    }
    link_sphere_centre_[l] = c;
    link_sphere_radius_[l] = r;
  }
  // The patch grown by kPatchReach, each point pulled onto the link's nearest box: the surface
  // around the patch, wrapping over the face's edges.
  reach_points_.resize(description.sensor_count());
  reach_radius_.assign(description.sensor_count(), 0.0);
  for (const auto& s : description.sensors()) {
    const auto& boxes = description.links()[s.link].collision;
    if (partners_[s.link].empty() || boxes.empty()) continue;
    const Eigen::Vector3d v_axis = s.normal.cross(s.u_axis);
    const double hu = s.size.x() / 2 + kPatchReach, hv = s.size.y() / 2 + kPatchReach;
    for (int i = 0; i < kReachGrid; ++i) {
      for (int j = 0; j < kReachGrid; ++j) {
        const double a = -1.0 + 2.0 * i / (kReachGrid - 1), b = -1.0 + 2.0 * j / (kReachGrid - 1);
        const Eigen::Vector3d p = s.centre + s.u_axis * (a * hu) + v_axis * (b * hv);
        Eigen::Vector3d best = p;
        double best_d = 1e9;
        for (const auto& box : boxes) {
          const Eigen::Vector3d local = box.origin.inverse() * p;
          const Eigen::Vector3d half = box.size / 2.0;
          const Eigen::Vector3d clamped = local.cwiseMax(-half).cwiseMin(half);
          const double d = (local - clamped).norm();
          if (d < best_d) {
            best_d = d;
            best = box.origin * clamped;
          }
        }
        reach_points_[s.id].push_back(best);
        reach_radius_[s.id] = std::max(reach_radius_[s.id], (best - s.centre).norm());
      }
    }
  }
}

void ContactModel::predict(std::span<const double> motors, const Eigen::Vector3d& up,
                           std::span<const float> measured, ExpectedContact& out) const {
  const std::size_t n = description_.sensor_count();
  if (measured.size() != n) {
    throw std::invalid_argument("ContactModel::predict: " + std::to_string(measured.size()) +
                                " readings for " + std::to_string(n) + " sensors");
  }
  out.pressure.assign(n, 0.0f);
  out.support.assign(n, false);
  out.self_contact.assign(n, false);
  out.load = 0.0;
  out.centre_of_pressure.setZero();
  out.standing = false;
  if (up.norm() < 1e-6 || !up.allFinite()) return;

  // A gravity-aligned frame at the root: z along up (yaw does not matter for statics).
  const Eigen::Quaterniond level =
      Eigen::Quaterniond::FromTwoVectors(up.normalized(), Eigen::Vector3d::UnitZ());
  Eigen::Isometry3d root = Eigen::Isometry3d::Identity();
  root.linear() = level.toRotationMatrix();
  const auto poses = description_.forward_kinematics(motors, root);
  const auto& sensors = description_.sensors();

  // Self-contact: the surface a patch reads from (the patch and kPatchReach around it) within
  // kSelfReach of a partner link's box. Bounding spheres first: most pairs are far apart.
  const auto& links = description_.links();
  std::vector<Eigen::Vector3d> sphere(links.size());
  std::vector<std::vector<Eigen::Isometry3d>> to_box(links.size());  // world -> box frame
  for (std::size_t l = 0; l < links.size(); ++l) {
    if (partners_[l].empty()) continue;
    sphere[l] = poses[l] * link_sphere_centre_[l];
    for (const auto& box : links[l].collision)
      to_box[l].push_back((poses[l] * box.origin).inverse());
  }
  auto distance = [](const Eigen::Isometry3d& to_box, const Eigen::Vector3d& size,
                     const Eigen::Vector3d& point) {
    return ((to_box * point).cwiseAbs() - size / 2.0).cwiseMax(0.0).norm();
  };
  for (const auto& s : sensors) {
    const auto& points = reach_points_[s.id];
    if (points.empty()) continue;
    const Eigen::Vector3d centre = poses[s.link] * s.centre;
    const double reach = reach_radius_[s.id] + kSelfReach;
    bool touching = false;
    for (int other : partners_[s.link]) {
      if ((sphere[other] - centre).norm() > reach + link_sphere_radius_[other]) continue;
      const auto& boxes = links[other].collision;
      for (std::size_t b = 0; b < boxes.size() && !touching; ++b) {
        if (distance(to_box[other][b], boxes[b].size, centre) > reach) continue;
        for (const auto& p : points) {
          if (distance(to_box[other][b], boxes[b].size, poses[s.link] * p) < kSelfReach) {
            touching = true;
            break;
          }
        }
      }
      if (touching) break;
    }
    out.self_contact[s.id] = touching;
  }

  // The wrench the soles must carry: gravity at the centre of mass, plus every reading off the
  // soles and off self-contact as a force pressing inward at its patch.
  double mass = 0.0;
  Eigen::Vector3d force = Eigen::Vector3d::Zero(), moment = Eigen::Vector3d::Zero();
  for (std::size_t l = 0; l < description_.links().size(); ++l) {
    const auto& in = description_.links()[l].inertial;
    if (in.mass <= 0.0) continue;
    const Eigen::Vector3d f(0, 0, -in.mass * kGravity);
    const Eigen::Vector3d at = poses[l] * in.com;
    force += f;
    moment += at.cross(f);
    mass += in.mass;
  }
  for (const auto& s : sensors) {
    if (is_support_[s.id] || out.self_contact[s.id]) continue;
    const float p = measured[s.id];
    if (!(p > 0.0f)) continue;
    const Eigen::Vector3d f = -(poses[s.link].linear() * s.normal) * (p * s.full_scale);
    const Eigen::Vector3d at = poses[s.link] * s.centre;
    force += f;
    moment += at.cross(f);
  }

  // The support sensors on the floor: facing down, within a few mm of the lowest one.
  std::vector<int> active;
  double lowest = 1e9;
  for (int id : support_) {
    const auto& s = sensors[id];
    if ((poses[s.link].linear() * s.normal).z() > -0.9) continue;
    lowest = std::min(lowest, (poses[s.link] * s.centre).z());
  }
  for (int id : support_) {
    const auto& s = sensors[id];
    if ((poses[s.link].linear() * s.normal).z() > -0.9) continue;
    if ((poses[s.link] * s.centre).z() < lowest + kFloorBand) active.push_back(id);
  }
  const double load = -force.z();
  if (active.empty() || load <= 0.0) return;
  // Moment balance about the centre of pressure c on the floor (height h), the floor's friction
  // cancelling the horizontal forces: c_x = (M_y - h F_x) / N, c_y = (-M_x - h F_y) / N.
  const double h = lowest;
  const Eigen::Vector2d cop((moment.y() - h * force.x()) / load,
                            (-moment.x() - h * force.y()) / load);
  out.load = load;
  out.centre_of_pressure = cop;

  // A rigid body on equal springs: f_i = a + b x_i + c y_i with the sum and first moments
  // matching the load and its centre; a sensor that would pull leaves the set (it lifts off).
  const std::size_t candidates = active.size();
  for (std::size_t round = 0; round < candidates && !active.empty(); ++round) {
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs(load, load * cop.x(), load * cop.y());
    for (int id : active) {
      const Eigen::Vector3d at = poses[sensors[id].link] * sensors[id].centre;
      const Eigen::Vector3d phi(1.0, at.x(), at.y());
      a += phi * phi.transpose();
    }
    const Eigen::Vector3d coef = a.completeOrthogonalDecomposition().solve(rhs);
    int worst = -1;
    double most_negative = 0.0;
    for (std::size_t i = 0; i < active.size(); ++i) {
      const Eigen::Vector3d at = poses[sensors[active[i]].link] * sensors[active[i]].centre;
      const double f = coef.dot(Eigen::Vector3d(1.0, at.x(), at.y()));
      if (f < most_negative) {
        most_negative = f;
        worst = static_cast<int>(i);
      }
    }
    if (worst < 0) {
      for (int id : active) {
        const Eigen::Vector3d at = poses[sensors[id].link] * sensors[id].centre;
        const double f = coef.dot(Eigen::Vector3d(1.0, at.x(), at.y()));
        out.pressure[id] = static_cast<float>(std::max(0.0, f) / sensors[id].full_scale);
        out.support[id] = true;
      }
      // Every sole of a foot that stands is on the floor, whatever the springs say it carries:
      // a heel the model lifts off (the weight rocked onto the toes) still rests on the floor,
      // reads what the real contact puts there, and no finger can reach under it.
      for (int id : support_) {
        const int link = sensors[id].link;
        if (std::ranges::any_of(active, [&](int a) { return sensors[a].link == link; })) {
          out.support[id] = true;
        }
      }
      out.standing = true;
      return;
    }
    active.erase(active.begin() + worst);
  }
}

}  // namespace tbt::robot
