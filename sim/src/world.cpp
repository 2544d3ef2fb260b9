#include "tbt/sim/world.hpp"

#include "tbt/robot/contact_model.hpp"

#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>

namespace tbt::sim {
namespace {

btVector3 to_bt(const Eigen::Vector3d& v) {
  return btVector3(v.x(), v.y(), v.z());
}
Eigen::Vector3d to_eigen(const btVector3& v) {
  return Eigen::Vector3d(v.x(), v.y(), v.z());
}
btQuaternion to_bt(const Eigen::Quaterniond& q) {
  return btQuaternion(q.x(), q.y(), q.z(), q.w());
}
Eigen::Quaterniond to_eigen(const btQuaternion& q) {
  return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z());
}
btTransform to_bt(const Eigen::Isometry3d& t) {
  return btTransform(to_bt(Eigen::Quaterniond(t.rotation())),
                     to_bt(Eigen::Vector3d(t.translation())));
}
Eigen::Isometry3d to_eigen(const btTransform& t) {
  Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
  r.linear() = to_eigen(t.getRotation()).normalized().toRotationMatrix();
  r.translation() = to_eigen(t.getOrigin());
  return r;
}

constexpr int kFloorGroup = 1;
constexpr int kRobotGroup = 2;
constexpr double kGravity = 9.81;

// Which pairs of the robot's own links may touch: not neighbours on a joint (their boxes meet at
// the joint's housing), and not pairs already touching in the zero posture. Everything else
// collides, so an arm pressed against the trunk stops there and the skin on both feels it.
struct SelfCollisionFilter final : btOverlapFilterCallback {
  const btMultiBody* body = nullptr;
  std::vector<std::vector<char>> allowed;  // [bullet link + 1][bullet link + 1]

  bool needBroadphaseCollision(btBroadphaseProxy* p0, btBroadphaseProxy* p1) const override {
    if ((p0->m_collisionFilterGroup & p1->m_collisionFilterMask) == 0 ||
        (p1->m_collisionFilterGroup & p0->m_collisionFilterMask) == 0) {
      return false;
    }
    const auto* a =
        btMultiBodyLinkCollider::upcast(static_cast<const btCollisionObject*>(p0->m_clientObject));
    const auto* b =
        btMultiBodyLinkCollider::upcast(static_cast<const btCollisionObject*>(p1->m_clientObject));
    if (a == nullptr || b == nullptr || a->m_multiBody != b->m_multiBody) return true;
    if (a->m_multiBody != body || allowed.empty()) return false;
    return allowed[a->m_link + 1][b->m_link + 1] != 0;
  }
};

void clear_applied_impulses(btMultiBodyConstraint& c) {
  for (int row = 0; row < c.getNumRows(); ++row) c.internalSetAppliedImpulse(row, 0.0);
}

// A contact or finger force on the robot's surface, in a link's URDF frame.
struct SurfaceForce {
  int link;
  Eigen::Vector3d point;
  Eigen::Vector3d outward_normal;
  double force;
};

}  // namespace

struct World::Impl {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  // Exact AABBs: btDbvtBroadphase keeps a pair while its proxies' AABBs fattened by 5 cm overlap,
  // which for a robot half a metre tall is most of them (257 pairs in the narrowphase each step
  // standing, 67 with this one); thirty proxies make its n^2 sweep cheap.
  btSimpleBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::unique_ptr<btMultiBody> body;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  std::unique_ptr<btCollisionShape> floor_shape;
  std::unique_ptr<btCollisionObject> floor;
  SelfCollisionFilter self_filter;

  // Description link index -> Bullet link index (-1: base). Links without a Bullet body (massless,
  // fixed to a parent: e.g. the IMU frame) map to -2 and are placed through their parent.
  std::vector<int> bullet_link;
  // Bullet link index + 1 -> description link index.
  std::vector<int> desc_link;
  std::vector<int> motor_bullet_link;          // per motor
  std::vector<btMultiBodyJointMotor*> motors;  // per motor, owned by `constraints`
  // Joint limits per motor (null for continuous joints), owned by `constraints`. A limit
  // constraint costs two solver rows every step, near its limit or not, and the rows dominate
  // the step: it is in the world only while the joint is close to a limit.
  std::vector<btMultiBodyJointLimitConstraint*> limits;
  std::vector<bool> limit_active;
  std::vector<double> setpoint, target, max_velocity;
  std::vector<double> effort;  // N m, from the last step (Bullet has no rows before the first)
  // Per Bullet link + 1 (0: the base): angular and linear velocity, link frame, for
  // centre_of_mass_velocity().
  std::vector<btVector3> link_omega, link_velocity;

  // Patches by link, for the skin: sensor ids.
  std::vector<std::vector<int>> patches_by_link;

  // Active virtual-finger touches and their remaining time.
  struct ActiveTouch {
    Touch touch;
    double elapsed = 0.0;
  };
  std::vector<ActiveTouch> touches;
  std::vector<SurfaceForce> forces;  // scratch, reused every step

  // IMU state for finite differences (filtered).
  bool imu_primed = false;
  Eigen::Vector3d imu_prev_pos = Eigen::Vector3d::Zero();
  // The last window's velocities and orientations (rings of imu_window steps + 1; `imu_head`
  // the newest, `imu_filled` how many are in).
  std::vector<Eigen::Vector3d> imu_vel;
  std::vector<Eigen::Quaterniond> imu_rot;
  std::size_t imu_head = 0, imu_filled = 0;

  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;
};

World::World(const robot::Description& d, WorldOptions o)
    : description_(d), options_(o), impl_(std::make_unique<Impl>()), rng_(o.seed) {}

World::~World() {
  if (impl_ && impl_->world) {
    for (auto* c : impl_->motors) impl_->world->removeMultiBodyConstraint(c);
    for (std::size_t k = 0; k < impl_->limits.size(); ++k) {
      if (impl_->limit_active[k]) impl_->world->removeMultiBodyConstraint(impl_->limits[k]);
    }
    if (impl_->body) impl_->world->removeMultiBody(impl_->body.get());
    for (auto& c : impl_->colliders) impl_->world->removeCollisionObject(c.get());
    if (impl_->floor) impl_->world->removeCollisionObject(impl_->floor.get());
  }
}

Result<std::unique_ptr<World>> World::create(const robot::Description& description,
                                             WorldOptions options) {
  if (options.step <= 0.0 || options.step > 0.01) {
    return make_error("physics step " + std::to_string(options.step) + " s is outside (0, 0.01]");
  }
  std::unique_ptr<World> w(new World(description, options));
  auto built = w->build();
  if (!built) return std::unexpected(built.error());
  w->reset();
  return w;
}

Result<void> World::build() {
  const auto& links = description_.links();
  const auto& joints = description_.joints();
  auto& im = *impl_;
  im.world = std::make_unique<btMultiBodyDynamicsWorld>(&im.dispatcher, &im.broadphase, &im.solver,
                                                        &im.config);
  im.world->setGravity(btVector3(0, 0, -kGravity));
  im.world->getSolverInfo().m_numIterations = options_.solver_iterations;
  // Warm-start the servo and joint-limit rows from the last step's impulses, as the contacts
  // already are: the legs on the floor (a closed chain) then converge in 10 iterations as they
  // did in 20 without it (WorldPhysics.AStandingRobotIsStill).
  im.world->getSolverInfo().m_solverMode |= SOLVER_USE_ARTICULATED_WARMSTARTING;

  support_pads_ = robot::support_sensors(description_);

  // Breadth-first from the root, so every Bullet parent index precedes its children.
  im.bullet_link.assign(links.size(), -2);
  std::vector<int> order;  // description link indices of Bullet links, in Bullet order
  std::deque<int> queue{0};
  im.bullet_link[0] = -1;
  while (!queue.empty()) {
    int l = queue.front();
    queue.pop_front();
    for (int j : links[l].child_joints) {
      int c = joints[j].child_link;
      const bool massless = links[c].inertial.mass <= 0.0;
      if (massless) {
        if (joints[j].type != robot::JointType::kFixed) {
          return make_error("link '" + links[c].name + "' moves on joint '" + joints[j].name +
                            "' but has no mass");
        }
        continue;  // placed through its parent; has no children of its own in Bullet
      }
      im.bullet_link[c] = static_cast<int>(order.size());
      order.push_back(c);
      queue.push_back(c);
    }
  }
  im.desc_link.assign(order.size() + 1, 0);
  im.desc_link[0] = 0;
  for (std::size_t i = 0; i < order.size(); ++i) im.desc_link[i + 1] = order[i];

  auto diag_inertia = [](const robot::Inertial& in) {
    // Box links are built with principal axes along the link axes; off-diagonal terms are dropped.
    return btVector3(in.inertia(0, 0), in.inertia(1, 1), in.inertia(2, 2));
  };
  const auto& root = links[0];
  im.body = std::make_unique<btMultiBody>(static_cast<int>(order.size()), root.inertial.mass,
                                          diag_inertia(root.inertial), false, false);
  im.body->setHasSelfCollision(true);  // which pairs: SelfCollisionFilter
  im.body->setUseGyroTerm(true);
  im.body->setLinearDamping(0.0);
  im.body->setAngularDamping(0.0);
  im.body->setMaxCoordinateVelocity(100.0);

  for (std::size_t i = 0; i < order.size(); ++i) {
    const auto& link = links[order[i]];
    const auto& joint = joints[link.parent_joint];
    const auto& parent = links[joint.parent_link];
    const int parent_bullet = im.bullet_link[joint.parent_link];
    // Bullet's link frame is at the COM, axes as the URDF link frame.
    const Eigen::Quaterniond rot_parent_to_this(joint.origin.rotation().transpose());
    const Eigen::Vector3d parent_com_to_pivot = joint.origin.translation() - parent.inertial.com;
    const Eigen::Vector3d pivot_to_com = link.inertial.com;
    const int bi = static_cast<int>(i);
    switch (joint.type) {
      case robot::JointType::kRevolute:
      case robot::JointType::kContinuous:
        im.body->setupRevolute(bi, link.inertial.mass, diag_inertia(link.inertial), parent_bullet,
                               to_bt(rot_parent_to_this), to_bt(joint.axis.normalized()),
                               to_bt(parent_com_to_pivot), to_bt(pivot_to_com), true);
        break;
      case robot::JointType::kPrismatic:
        im.body->setupPrismatic(bi, link.inertial.mass, diag_inertia(link.inertial), parent_bullet,
                                to_bt(rot_parent_to_this), to_bt(joint.axis.normalized()),
                                to_bt(parent_com_to_pivot), to_bt(pivot_to_com), true);
        break;
      case robot::JointType::kFixed:
        im.body->setupFixed(bi, link.inertial.mass, diag_inertia(link.inertial), parent_bullet,
                            to_bt(rot_parent_to_this), to_bt(parent_com_to_pivot),
                            to_bt(pivot_to_com));
        break;
    }
  }
  im.body->finalizeMultiDof();
  im.world->addMultiBody(im.body.get());

  // Colliders: the link's boxes in its COM frame.
  for (std::size_t bi = 0; bi <= order.size(); ++bi) {
    const auto& link = links[im.desc_link[bi]];
    if (link.collision.empty()) continue;
    auto compound = std::make_unique<btCompoundShape>();
    for (const auto& box : link.collision) {
      auto shape = std::make_unique<btBoxShape>(to_bt(Eigen::Vector3d(box.size * 0.5)));
      Eigen::Isometry3d in_com = Eigen::Translation3d(-link.inertial.com) * box.origin;
      compound->addChildShape(to_bt(in_com), shape.get());
      im.shapes.push_back(std::move(shape));
    }
    // Support pads: a sphere under each sole sensor, protruding a little below the sole, so the
    // robot stands on its sensors as a real one stands on its load cells. A flat box on a flat
    // floor touches at its four corners only, and how the weight is split between corners (and
    // between the feet) is left to the solver's iteration order: the readings wandered by up to
    // a third of full scale at a fixed posture. On soft pads the split is the statics' one.
    const int desc_index = im.desc_link[bi];
    bool has_pads = false;
    for (int id : support_pads_) {
      const auto& s = description_.sensors()[id];
      if (s.link != desc_index) continue;
      const double r = std::min({kPadRadius, 0.5 * s.size.x(), 0.5 * s.size.y()});
      auto sphere = std::make_unique<btSphereShape>(r);
      const Eigen::Vector3d centre = s.centre + s.normal * (kPadProtrusion - r);
      compound->addChildShape(btTransform(btQuaternion::getIdentity(),
                                          to_bt(Eigen::Vector3d(centre - link.inertial.com))),
                              sphere.get());
      im.shapes.push_back(std::move(sphere));
      has_pads = true;
    }
    const int bullet_index = static_cast<int>(bi) - 1;
    auto collider = std::make_unique<btMultiBodyLinkCollider>(im.body.get(), bullet_index);
    collider->setCollisionShape(compound.get());
    collider->setFriction(options_.floor_friction);
    if (has_pads) {
      // A pad is a stiff spring (a load cell under a rubber sole), not a rigid constraint: the
      // statically indeterminate split of the weight over many contacts becomes determinate.
      collider->setContactStiffnessAndDamping(options_.pad_stiffness, options_.pad_damping);
    }
    im.world->addCollisionObject(collider.get(), kRobotGroup, kFloorGroup | kRobotGroup);
    if (bullet_index < 0) {
      im.body->setBaseCollider(collider.get());
    } else {
      im.body->getLink(bullet_index).m_collider = collider.get();
    }
    im.shapes.push_back(std::move(compound));
    im.colliders.push_back(std::move(collider));
  }

  find_self_collision_pairs();

  // The floor: a large static box whose top face is z = 0.
  im.floor_shape = std::make_unique<btBoxShape>(btVector3(50, 50, 0.5));
  im.floor = std::make_unique<btCollisionObject>();
  im.floor->setCollisionShape(im.floor_shape.get());
  im.floor->setWorldTransform(btTransform(btQuaternion::getIdentity(), btVector3(0, 0, -0.5)));
  im.floor->setFriction(options_.floor_friction);
  im.world->addCollisionObject(im.floor.get(), kFloorGroup, kRobotGroup);

  // Servos and joint limits per motor.
  const std::size_t m = description_.motor_count();
  im.motors.assign(m, nullptr);
  im.limits.assign(m, nullptr);
  im.limit_active.assign(m, false);
  im.motor_bullet_link.assign(m, -1);
  im.setpoint.assign(m, 0.0);
  im.target.assign(m, 0.0);
  im.max_velocity.assign(m, 0.0);
  im.effort.assign(m, 0.0);
  modes_.assign(m, JointMode::kPosition);
  for (std::size_t k = 0; k < m; ++k) {
    const auto& joint = description_.motor_joint(k);
    const int bl = im.bullet_link[joint.child_link];
    if (bl < 0) return make_error("motor joint '" + joint.name + "' moves a link without mass");
    im.motor_bullet_link[k] = bl;
    auto motor = std::make_unique<btMultiBodyJointMotor>(im.body.get(), bl, 0.0,
                                                         joint.max_effort * options_.step);
    motor->finalizeMultiDof();  // its rows' storage, which reset() clears before any step
    im.motors[k] = motor.get();
    im.world->addMultiBodyConstraint(motor.get());
    im.constraints.push_back(std::move(motor));
    if (joint.type != robot::JointType::kContinuous) {
      auto limit = std::make_unique<btMultiBodyJointLimitConstraint>(im.body.get(), bl, joint.lower,
                                                                     joint.upper);
      limit->finalizeMultiDof();
      // Added to the world only while the joint is near a limit (see update_limits()).
      im.limits[k] = limit.get();
      im.constraints.push_back(std::move(limit));
    }
  }

  im.patches_by_link.assign(links.size(), {});
  for (const auto& s : description_.sensors()) im.patches_by_link[s.link].push_back(s.id);
  skin_.assign(description_.sensor_count(), 0.0f);
  skin_force_.assign(description_.sensor_count(), 0.0);
  return {};
}

void World::find_self_collision_pairs() {
  auto& im = *impl_;
  const int n = im.body->getNumLinks() + 1;
  im.self_filter.body = im.body.get();
  im.self_filter.allowed.assign(n, std::vector<char>(n, 0));
  im.world->getPairCache()->setOverlapFilterCallback(&im.self_filter);
  // The same pairs the interpreter's contact model predicts self-contact for.
  self_pairs_ = robot::self_contact_pairs(description_);
  for (auto [a, b] : self_pairs_) {
    const int ba = im.bullet_link[a], bb = im.bullet_link[b];
    if (ba == -2 || bb == -2) continue;
    im.self_filter.allowed[ba + 1][bb + 1] = 1;
    im.self_filter.allowed[bb + 1][ba + 1] = 1;
  }
}

Eigen::Isometry3d World::standing_base() const {
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  // A millimetre of clearance: the robot settles onto its soles in the first steps.
  base.translation().z() =
      description_.standing_height() + (support_pads_.empty() ? 0.0 : kPadProtrusion) + 0.001;
  return base;
}

std::string World::check_reset(const std::vector<double>& posture,
                               const std::optional<Eigen::Isometry3d>& base) const {
  if (posture.size() > description_.motor_count()) {
    return "a posture of " + std::to_string(posture.size()) + " angles for " +
           std::to_string(description_.motor_count()) + " motors";
  }
  for (std::size_t k = 0; k < posture.size(); ++k) {
    if (!std::isfinite(posture[k]))
      return "posture angle of " + description_.motor_joint(k).name + " is not finite";
  }
  if (base) {
    const Eigen::Matrix3d r = base->linear();
    if (!r.allFinite() || !(std::abs(r.determinant() - 1.0) < 1e-6) ||
        !(r * r.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-6)) {
      return "the base orientation is not a finite rotation";
    }
    const Eigen::Vector3d p = base->translation();
    if (!p.allFinite() || p.norm() > kMaxBaseReach) {
      char what[96];
      std::snprintf(what, sizeof what, "the base position is not finite or farther than %g m",
                    kMaxBaseReach);
      return what;
    }
  }
  return {};
}

void World::reset(const std::vector<double>& posture,
                  const std::optional<Eigen::Isometry3d>& base) {
  auto& im = *impl_;
  diverged_.clear();
  const Eigen::Isometry3d root_pose = base.value_or(standing_base());
  const Eigen::Isometry3d com_pose =
      root_pose * Eigen::Translation3d(description_.links()[0].inertial.com);
  im.body->setBaseWorldTransform(to_bt(com_pose));
  im.body->setBaseVel(btVector3(0, 0, 0));
  im.body->setBaseOmega(btVector3(0, 0, 0));
  for (int i = 0; i < im.body->getNumLinks(); ++i) {
    im.body->setJointPos(i, 0.0);
    im.body->setJointVel(i, 0.0);
  }
  for (std::size_t k = 0; k < description_.motor_count(); ++k) {
    const auto& joint = description_.motor_joint(k);
    double q = k < posture.size() ? posture[k] : 0.0;
    q = std::clamp(q, joint.lower, joint.upper);
    im.body->setJointPos(im.motor_bullet_link[k], q);
    im.setpoint[k] = im.target[k] = q;
    im.effort[k] = 0.0;
    im.max_velocity[k] = joint.max_velocity;
    modes_[k] = JointMode::kPosition;
  }
  im.body->clearForcesAndTorques();
  im.body->clearVelocities();
  // The servo and limit rows warm-start from these: a reset run is the same as a fresh one.
  for (auto& c : im.constraints) clear_applied_impulses(*c);
  im.body->forwardKinematics(im.scratch_q, im.scratch_m);
  im.body->updateCollisionObjectWorldTransforms(im.scratch_q, im.scratch_m);
  // Forget contacts from before the reset.
  for (auto& c : im.colliders) {
    if (c->getBroadphaseHandle() != nullptr) {
      im.world->getBroadphase()->getOverlappingPairCache()->cleanProxyFromPairs(
          c->getBroadphaseHandle(), &im.dispatcher);
    }
  }
  im.touches.clear();
  im.imu_primed = false;
  std::fill(skin_force_.begin(), skin_force_.end(), 0.0);
  skin_samples_ = 0;
  std::fill(skin_.begin(), skin_.end(), 0.0f);
  update_imu();
}

void World::set_target(std::size_t motor, double position, double max_velocity) {
  auto& im = *impl_;
  const auto& joint = description_.motor_joint(motor);
  im.target[motor] = std::clamp(position, joint.lower, joint.upper);
  // A command may ask for slower than the servo, never faster.
  im.max_velocity[motor] =
      (max_velocity > 0.0) ? std::min(max_velocity, joint.max_velocity) : joint.max_velocity;
}

void World::set_mode(std::size_t motor, JointMode mode) {
  auto& im = *impl_;
  if (mode != JointMode::kPosition || modes_[motor] != JointMode::kPosition) {
    // Leaving or entering compliance: hold where the joint is now, never snap back.
    im.setpoint[motor] = joint_position(motor);
    if (mode == JointMode::kPosition && modes_[motor] != JointMode::kPosition) {
      im.target[motor] = im.setpoint[motor];
    }
  }
  modes_[motor] = mode;
}

std::string World::check_touch(const Touch& touch) const {
  if (touch.link < 0 || touch.link >= static_cast<int>(description_.links().size()))
    return "no link " + std::to_string(touch.link);
  char range[96];
  if (!(touch.force > 0.0 && touch.force <= kMaxTouchForce)) {
    std::snprintf(range, sizeof range, "force %g N is outside (0, %g]", touch.force,
                  kMaxTouchForce);
    return range;
  }
  if (!(touch.duration > 0.0 && touch.duration <= kMaxTouchDuration)) {
    std::snprintf(range, sizeof range, "duration %g s is outside (0, %g]", touch.duration,
                  kMaxTouchDuration);
    return range;
  }
  if (!touch.point.allFinite() || touch.point.norm() > kMaxTouchReach) {
    std::snprintf(range, sizeof range, "point (%g, %g, %g) is not within %g m of the link",
                  touch.point.x(), touch.point.y(), touch.point.z(), kMaxTouchReach);
    return range;
  }
  if (!touch.normal.allFinite() || touch.normal.norm() < 1e-9)
    return "the normal is not a direction";
  return {};
}

bool World::add_touch(const Touch& touch) {
  if (!check_touch(touch).empty()) return false;
  Touch t = touch;
  t.normal.normalize();
  impl_->touches.push_back({t, 0.0});
  return true;
}

bool World::touch_sensor(int id, double force, double duration) {
  if (id < 0 || id >= static_cast<int>(description_.sensor_count())) return false;
  const auto& s = description_.sensors()[id];
  return add_touch(Touch{s.link, s.centre, s.normal, force, duration});
}

void World::apply_servos() {
  auto& im = *impl_;
  const double dt = options_.step;
  for (std::size_t k = 0; k < im.motors.size(); ++k) {
    const auto& joint = description_.motor_joint(k);
    auto* motor = im.motors[k];
    const int bl = im.motor_bullet_link[k];
    const double q = im.body->getJointPos(bl);
    const double v = im.body->getJointVel(bl);
    // Viscous damping of the gearbox (Bullet leaves it to the user).
    if (joint.damping > 0.0) im.body->addJointTorque(bl, -joint.damping * v);
    switch (modes_[k]) {
      case JointMode::kPosition: {
        // The servo's setpoint slews toward the target at no more than its speed limit.
        const double step = std::clamp(im.target[k] - im.setpoint[k], -im.max_velocity[k] * dt,
                                       im.max_velocity[k] * dt);
        im.setpoint[k] += step;
        // A velocity loop closed on the position error, its output clamped to the servo's own
        // speed limit (the URDF's): a joint lagging its setpoint (held back, or just released)
        // catches up no faster than the servo can turn. The command's speed paces the setpoint
        // only: clamping the correction to it too left a joint commanded to stay put at 5 % of
        // the soft speed (0.05 rad/s) unable to hold against a slow drift, and a squatting
        // robot's waist crept to its limit. (Bullet's position term is not clamped and overshot.)
        const double limit = joint.max_velocity > 0.0 ? joint.max_velocity : im.max_velocity[k];
        const double v =
            std::clamp(step / dt + options_.servo_gain * (im.setpoint[k] - q) / dt, -limit, limit);
        motor->setPositionTarget(im.setpoint[k], 0.0);
        motor->setVelocityTarget(v, 1.0);
        motor->setMaxAppliedImpulse(joint.max_effort * dt);
        break;
      }
      case JointMode::kCompliant:
        // Back-drivable: only a little friction resists a push; remember where it was left.
        im.setpoint[k] = im.target[k] = q;
        motor->setPositionTarget(q, 0.0);
        motor->setVelocityTarget(0.0, 1.0);
        motor->setMaxAppliedImpulse((options_.compliant_torque + joint.friction) * dt);
        break;
      case JointMode::kTorqueOff:
        im.setpoint[k] = im.target[k] = q;
        motor->setPositionTarget(q, 0.0);
        motor->setVelocityTarget(0.0, 1.0);
        motor->setMaxAppliedImpulse(joint.friction * dt);
        break;
    }
  }
}

Eigen::Isometry3d World::link_pose(int link) const {
  const auto& im = *impl_;
  const int bl = im.bullet_link[link];
  if (bl == -2) {
    const auto& joint = description_.joints()[description_.links()[link].parent_joint];
    return link_pose(joint.parent_link) * joint.origin;
  }
  btTransform com =
      (bl < 0) ? im.body->getBaseWorldTransform() : im.body->getLink(bl).m_cachedWorldTransform;
  return to_eigen(com) * Eigen::Translation3d(-description_.links()[link].inertial.com);
}

void World::apply_touches() {
  auto& im = *impl_;
  const double dt = options_.step;
  for (auto& at : im.touches) {
    const Touch& t = at.touch;
    // A 50 ms ramp at both ends: a finger presses in, it does not strike like a hammer (with
    // 10 ms the step's overshoot toppled the robot at 2 N on the forehead, below the static
    // limit of about 2.9 N that its feet allow there).
    constexpr double kRamp = 0.05;
    const double ramp = std::min(
        {1.0, (at.elapsed + dt) / kRamp, std::max(0.0, (t.duration - at.elapsed) / kRamp)});
    const double f = t.force * ramp;
    const Eigen::Isometry3d pose = link_pose(t.link);
    const Eigen::Vector3d point_w = pose * t.point;
    const Eigen::Vector3d force_w = -(pose.linear() * t.normal) * f;  // pressing inward
    const int bl = im.bullet_link[t.link];
    // Forces act at the COM in Bullet: add the moment of the off-centre push.
    int owner = t.link;
    int owner_bl = bl;
    while (owner_bl == -2) {
      owner = description_.joints()[description_.links()[owner].parent_joint].parent_link;
      owner_bl = im.bullet_link[owner];
    }
    const Eigen::Vector3d com_w = link_pose(owner) * description_.links()[owner].inertial.com;
    const Eigen::Vector3d torque_w = (point_w - com_w).cross(force_w);
    if (owner_bl < 0) {
      im.body->addBaseForce(to_bt(force_w));
      im.body->addBaseTorque(to_bt(torque_w));
    } else {
      im.body->addLinkForce(owner_bl, to_bt(force_w));
      im.body->addLinkTorque(owner_bl, to_bt(torque_w));
    }
    if (options_.skin && f > 0.0) im.forces.push_back({t.link, t.point, t.normal, f});
    at.elapsed += dt;
  }
  std::erase_if(im.touches,
                [](const Impl::ActiveTouch& a) { return a.elapsed >= a.touch.duration; });
}

void World::accumulate_contacts() {
  auto& im = *impl_;
  const double dt = options_.step;
  const int n = im.dispatcher.getNumManifolds();
  for (int i = 0; i < n; ++i) {
    const btPersistentManifold* mf = im.dispatcher.getManifoldByIndexInternal(i);
    const auto* a = btMultiBodyLinkCollider::upcast(mf->getBody0());
    const auto* b = btMultiBodyLinkCollider::upcast(mf->getBody1());
    const bool robot_is_a = a != nullptr && a->m_multiBody == im.body.get();
    const bool robot_is_b = b != nullptr && b->m_multiBody == im.body.get();
    // Self-contact: both sides are the robot's, and both sides' skin feels it.
    for (int side = 0; side < 2; ++side) {
      const bool on_a = side == 0;
      if (on_a ? !robot_is_a : !robot_is_b) continue;
      const auto* collider = on_a ? a : b;
      const int link = im.desc_link[collider->m_link + 1];
      if (im.patches_by_link[link].empty()) continue;
      const Eigen::Isometry3d inv = link_pose(link).inverse();
      for (int p = 0; p < mf->getNumContacts(); ++p) {
        const btManifoldPoint& pt = mf->getContactPoint(p);
        const double force = pt.getAppliedImpulse() / dt;
        if (force <= 0.0) continue;
        const Eigen::Vector3d pw =
            to_eigen(on_a ? pt.getPositionWorldOnA() : pt.getPositionWorldOnB());
        // m_normalWorldOnB points from B toward A: out of B's surface.
        const Eigen::Vector3d nw = to_eigen(pt.m_normalWorldOnB) * (on_a ? -1.0 : 1.0);
        im.forces.push_back({link, inv * pw, inv.linear() * nw, force});
      }
    }
  }
  // Each surface force goes to the nearest patch of its link that faces the same way, if close:
  // Bullet reports box contacts at face corners, which a real skin would feel on the nearby patch.
  constexpr double kReach = 0.015;  // m from the patch's edge
  constexpr double kPlane = 0.01;   // m off the patch's plane
  for (const auto& f : im.forces) {
    int best = -1;
    double best_d = kReach;
    for (int id : im.patches_by_link[f.link]) {
      const auto& s = description_.sensors()[id];
      if (s.normal.dot(f.outward_normal) < 0.7) continue;
      const Eigen::Vector3d d = f.point - s.centre;
      if (std::abs(d.dot(s.normal)) > kPlane) continue;
      const Eigen::Vector3d v_axis = s.normal.cross(s.u_axis);
      const double du = std::max(0.0, std::abs(d.dot(s.u_axis)) - 0.5 * s.size.x());
      const double dv = std::max(0.0, std::abs(d.dot(v_axis)) - 0.5 * s.size.y());
      const double dist = std::hypot(du, dv);
      if (dist < best_d || (dist == 0.0 && best_d == 0.0 && best < 0)) {
        best_d = dist;
        best = id;
      }
    }
    if (best >= 0) skin_force_[best] += f.force;
  }
  im.forces.clear();
  ++skin_samples_;
}

void World::update_skin() {
  if (skin_samples_ == 0) return;
  const auto& sensors = description_.sensors();
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    // The sensor integrates over the sampling interval, as a real one does.
    const double mean = skin_force_[i] / skin_samples_;
    double p = mean / sensors[i].full_scale;
    if (sensors[i].noise > 0.0) p += std::normal_distribution<double>(0.0, sensors[i].noise)(rng_);
    skin_[i] = static_cast<float>(std::clamp(p, 0.0, 1.0));
    skin_force_[i] = 0.0;
  }
  skin_samples_ = 0;
}

void World::update_imu() {
  auto& im = *impl_;
  const auto& imu = description_.imu();
  const Eigen::Isometry3d pose = link_pose(imu.link) * imu.origin;
  const Eigen::Vector3d pos = pose.translation();
  const Eigen::Quaterniond rot(pose.linear());
  const double dt = options_.step;
  const std::size_t ring = static_cast<std::size_t>(
                               std::max(1L, std::lround(options_.imu_window / dt))) + 1;
  if (!im.imu_primed || im.imu_vel.size() != ring) {
    im.imu_vel.assign(ring, Eigen::Vector3d::Zero());
    im.imu_rot.assign(ring, rot);
    im.imu_head = 0;
    im.imu_filled = 1;
    im.imu_prev_pos = pos;
    im.imu_primed = true;
  } else {
    im.imu_head = (im.imu_head + 1) % ring;
    im.imu_vel[im.imu_head] = (pos - im.imu_prev_pos) / dt;
    im.imu_rot[im.imu_head] = rot;
    im.imu_filled = std::min(im.imu_filled + 1, ring);
    im.imu_prev_pos = pos;
  }
  // The mean over the window (or what of it there is yet): velocity change and rotation over it.
  const std::size_t oldest = (im.imu_head + ring - (im.imu_filled - 1)) % ring;
  const double span = static_cast<double>(im.imu_filled - 1) * dt;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  if (span > 0.0) {
    acc = (im.imu_vel[im.imu_head] - im.imu_vel[oldest]) / span;
    const Eigen::AngleAxisd delta(im.imu_rot[oldest].conjugate() * rot);
    omega = delta.axis() * (delta.angle() / span);
  }
  imu_.orientation = rot;
  imu_.angular_velocity = omega;
  imu_.linear_acceleration = rot.conjugate() * (acc + Eigen::Vector3d(0, 0, kGravity));
}

void World::update_limits() {
  auto& im = *impl_;
  for (std::size_t k = 0; k < im.limits.size(); ++k) {
    if (im.limits[k] == nullptr) continue;
    const auto& joint = description_.motor_joint(k);
    const int bl = im.motor_bullet_link[k];
    const double q = im.body->getJointPos(bl);
    // Near means: within 0.03 rad, or within ten steps at the joint's present speed.
    const double margin = 0.03 + std::abs(im.body->getJointVel(bl)) * 10.0 * options_.step;
    const bool near = q < joint.lower + margin || q > joint.upper - margin;
    if (near != im.limit_active[k]) {
      if (near) {
        clear_applied_impulses(*im.limits[k]);  // not the impulse of its last time at the limit
        im.world->addMultiBodyConstraint(im.limits[k]);
      } else {
        im.world->removeMultiBodyConstraint(im.limits[k]);
      }
      im.limit_active[k] = near;
    }
  }
}

void World::step() {
  auto& im = *impl_;
  if (!diverged_.empty()) return;
  update_limits();
  apply_servos();
  apply_touches();
  im.world->stepSimulation(options_.step, 0, options_.step);
  time_ += options_.step;
  ++steps_;
  for (std::size_t k = 0; k < im.motors.size(); ++k) {
    im.effort[k] = im.motors[k]->getAppliedImpulse(0) / options_.step;
  }
  if (options_.skin) {
    accumulate_contacts();
  } else {
    im.forces.clear();
  }
  if (options_.imu) update_imu();
  check_finite();
}

// Bullet carries a NaN or an infinity forward for good; caught at the step that made it.
void World::check_finite() {
  auto& im = *impl_;
  char what[160];
  const btTransform base = im.body->getBaseWorldTransform();
  const btVector3& o = base.getOrigin();
  const btQuaternion r = base.getRotation();
  const btVector3 v = im.body->getBaseVel();
  bool ok = std::isfinite(o.x()) && std::isfinite(o.y()) && std::isfinite(o.z()) &&
            std::isfinite(r.x()) && std::isfinite(r.y()) && std::isfinite(r.z()) &&
            std::isfinite(r.w()) && std::isfinite(v.x()) && std::isfinite(v.y()) &&
            std::isfinite(v.z());
  if (!ok) {
    std::snprintf(what, sizeof what, "the base pose or velocity is not finite at t=%.3f s", time_);
    diverged_ = what;
    return;
  }
  for (std::size_t k = 0; k < im.motors.size(); ++k) {
    const int link = im.motor_bullet_link[k];
    if (!std::isfinite(im.body->getJointPos(link)) || !std::isfinite(im.body->getJointVel(link))) {
      std::snprintf(what, sizeof what, "joint %s is not finite at t=%.3f s",
                    description_.motor_joint(k).name.c_str(), time_);
      diverged_ = what;
      return;
    }
  }
}

double World::joint_position(std::size_t motor) const {
  return impl_->body->getJointPos(impl_->motor_bullet_link[motor]);
}

double World::joint_velocity(std::size_t motor) const {
  return impl_->body->getJointVel(impl_->motor_bullet_link[motor]);
}

double World::joint_effort(std::size_t motor) const {
  return impl_->effort[motor];
}

Eigen::Vector3d World::centre_of_mass() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double mass = 0.0;
  for (std::size_t l = 0; l < description_.links().size(); ++l) {
    const auto& in = description_.links()[l].inertial;
    if (in.mass <= 0.0) continue;
    sum += in.mass * (link_pose(static_cast<int>(l)) * in.com);
    mass += in.mass;
  }
  return mass > 0.0 ? Eigen::Vector3d(sum / mass) : Eigen::Vector3d::Zero();
}

Eigen::Vector3d World::centre_of_mass_velocity() const {
  auto& im = *impl_;
  const auto n = static_cast<std::size_t>(im.body->getNumLinks()) + 1;
  im.link_omega.resize(n);
  im.link_velocity.resize(n);
  // Each Bullet link's frame sits at its description link's centre of mass (link_pose), so its
  // linear velocity is that link's centre of mass velocity.
  im.body->compTreeLinkVelocities(im.link_omega.data(), im.link_velocity.data());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double mass = 0.0;
  for (std::size_t l = 0; l < description_.links().size(); ++l) {
    const auto& in = description_.links()[l].inertial;
    const int bl = im.bullet_link[l];
    if (in.mass <= 0.0 || bl < -1) continue;
    const btVector3 v = im.body->localDirToWorld(bl, im.link_velocity[static_cast<std::size_t>(bl + 1)]);
    sum += in.mass * Eigen::Vector3d(v.x(), v.y(), v.z());
    mass += in.mass;
  }
  return mass > 0.0 ? Eigen::Vector3d(sum / mass) : Eigen::Vector3d::Zero();
}

}  // namespace tbt::sim
