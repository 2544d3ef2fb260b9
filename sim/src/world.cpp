#include "tbt/sim/world.hpp"

#include "tbt/robot/contact_model.hpp"

#include <BulletCollision/CollisionDispatch/btCompoundCompoundCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btSphereBoxCollisionAlgorithm.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <limits>
#include <map>

namespace tbt::sim {
namespace {

// sum + a · b over n entries, added in order (as Bullet's own loops add them: the same rows to
// the bit).
btScalar dot_n(const btScalar* a, const btScalar* b, int n, btScalar sum = 0) {
  for (int i = 0; i < n; ++i) sum += a[i] * b[i];
  return sum;
}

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
// Explicit servos: steps between refreshes of the joints' free inertia (it changes with the
// posture, slowly at a servo's speed; a refresh costs a pass over the tree per joint).
constexpr std::uint64_t kServoInertiaEvery = 10;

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

// What a child shape of a link's compound is: the description link it belongs to (with
// WorldOptions::merge_fixed_links a Bullet body carries several), and for a sole pad its sensor and
// its one friction direction (WorldOptions::friction_directions = 1).
struct ShapeInfo {
  const std::vector<std::vector<char>>* allowed = nullptr;  // [link][link]: may touch (the world's)
  int link = -1;
  int pad = -1;                                  // sensor id of the pad, or -1
  btVector3 friction_axis = btVector3(0, 0, 0);  // pad: in the collider's (Bullet body's) frame
};

const ShapeInfo* shape_info(const btCollisionObject* object, int child) {
  const auto* shape = object->getCollisionShape();
  if (shape == nullptr || !shape->isCompound()) return nullptr;
  const auto* compound = static_cast<const btCompoundShape*>(shape);
  if (child < 0 || child >= compound->getNumChildShapes()) return nullptr;
  return static_cast<const ShapeInfo*>(compound->getChildShape(child)->getUserPointer());
}

// Self-contact between two Bullet bodies is filtered by body pair (SelfCollisionFilter); a body
// that carries merged links also needs it by link: a thigh's pad may touch the calf's, the thigh's
// box not the shin's (parent and child at the knee). Shapes of other worlds or without an info
// always collide.
bool child_shapes_may_touch(const btCollisionShape* a, const btCollisionShape* b) {
  const auto* ia = static_cast<const ShapeInfo*>(a->getUserPointer());
  const auto* ib = static_cast<const ShapeInfo*>(b->getUserPointer());
  if (ia == nullptr || ib == nullptr || ia->allowed == nullptr || ia->allowed != ib->allowed) {
    return true;
  }
  return (*ia->allowed)[ia->link][ib->link] != 0;
}

// Bullet's multibody solver, with the contact rows set up as Bullet sets them
// (btMultiBodyConstraintSolver::convertMultiBodyContact and setupMultiBodyContactConstraint, 3.24),
// two differences aside:
//
// - A contact row's response M^-1 J^T costs Bullet a pass over the tree, three per contact (the
//   normal, two friction directions), 48 for the pads under two feet. A row on a link is a
//   combination of the link's six rows at its origin (J = [r x d; d] . J_link, so
//   M^-1 J^T = [r x d; d] . M^-1 J_link^T); for a link with more contact rows than six (a foot
//   on its pads) the six responses are computed once a step and each row is their combination:
//   the same rows to float rounding, 12 passes for the feet instead of 48
//   (WorldOptions::link_contact_responses).
// - One friction row per contact when asked (WorldOptions::friction_directions = 1). Bullet's own
//   single-direction path puts every contact's row along a fixed direction of its normal
//   (btPlaneSpace1: every floor contact along the same world axis, so the robot would slide
//   freely along the other), and its path for directions set by the user drops the normal rows'
//   warm start; here a pad's row is along its own direction (ShapeInfo::friction_axis, in the
//   contact plane), any other contact's along its sliding velocity (Bullet's fixed one when it
//   does not slide).
//
// A manifold with rolling or spinning friction (none here) is left to Bullet.
class Solver final : public btMultiBodyConstraintSolver {
 public:
  int friction_directions = 2;
  bool link_responses = true;
  bool bullet_cone = false;  // WorldOptions::bullet_friction_cone

 protected:
  // Bullet's iteration (btMultiBodyConstraintSolver::solveSingleIteration, 3.24), the friction
  // cone's clip aside (cone_friction()).
  btScalar solveSingleIteration(int iteration, btCollisionObject** bodies, int body_count,
                                btPersistentManifold** manifolds, int manifold_count,
                                btTypedConstraint** constraints, int constraint_count,
                                const btContactSolverInfo& info, btIDebugDraw* debug) override {
    if (bullet_cone) {
      return btMultiBodyConstraintSolver::solveSingleIteration(
          iteration, bodies, body_count, manifolds, manifold_count, constraints, constraint_count,
          info, debug);
    }
    btScalar residual2 = btSequentialImpulseConstraintSolver::solveSingleIteration(
        iteration, bodies, body_count, manifolds, manifold_count, constraints, constraint_count,
        info, debug);
    auto done = [&residual2](btMultiBodySolverConstraint& c, btScalar residual) {
      residual2 = btMax(residual2, residual * residual);
      if (c.m_multiBodyA != nullptr) c.m_multiBodyA->setPosUpdated(false);
      if (c.m_multiBodyB != nullptr) c.m_multiBodyB->setPosUpdated(false);
    };
    for (int i = 0; i < info.m_numNonContactInnerIterations; ++i) {
      btScalar non_contact = 0;
      const int n = m_multiBodyNonContactConstraints.size();
      for (int j = 0; j < n; j++) {
        btMultiBodySolverConstraint& c =
            m_multiBodyNonContactConstraints[iteration & 1 ? j : n - 1 - j];
        const btScalar residual = resolveSingleConstraintRowGeneric(c);
        non_contact = btMax(non_contact, residual * residual);
        if (c.m_multiBodyA != nullptr) c.m_multiBodyA->setPosUpdated(false);
        if (c.m_multiBodyB != nullptr) c.m_multiBodyB->setPosUpdated(false);
      }
      if (i + 1 == info.m_numNonContactInnerIterations) residual2 = btMax(residual2, non_contact);
    }
    const bool solve = iteration < info.m_numIterations;
    for (int j = 0; j < m_multiBodyNormalContactConstraints.size(); j++) {
      btMultiBodySolverConstraint& c = m_multiBodyNormalContactConstraints[j];
      done(c, solve ? resolveSingleConstraintRowGeneric(c) : 0);
    }
    if (!solve) return residual2;
    auto normal_impulse = [this](const btMultiBodySolverConstraint& f) {
      return m_multiBodyNormalContactConstraints[f.m_frictionIndex].m_appliedImpulse;
    };
    if ((info.m_solverMode & SOLVER_USE_2_FRICTION_DIRECTIONS) &&
        (info.m_solverMode & SOLVER_DISABLE_IMPLICIT_CONE_FRICTION) == 0) {
      for (int j = 0; j < m_multiBodySpinningFrictionContactConstraints.size(); j++) {
        btMultiBodySolverConstraint& f = m_multiBodySpinningFrictionContactConstraints[j];
        const btScalar total = normal_impulse(f);
        if (total > 0) {
          f.m_lowerLimit = -(f.m_friction * total);
          f.m_upperLimit = f.m_friction * total;
          done(f, resolveSingleConstraintRowGeneric(f));
        }
      }
      for (auto* rows : {&m_multiBodyTorsionalFrictionContactConstraints,
                         &m_multiBodyFrictionContactConstraints}) {
        const bool torsional = rows == &m_multiBodyTorsionalFrictionContactConstraints;
        for (int j = 0; j + 1 < rows->size(); j += 2) {
          btMultiBodySolverConstraint& a = (*rows)[j];
          btMultiBodySolverConstraint& b = (*rows)[j + 1];
          const btScalar total = normal_impulse(a);
          if (a.m_frictionIndex != b.m_frictionIndex || (torsional && total <= 0)) continue;
          a.m_lowerLimit = -(a.m_friction * total);
          a.m_upperLimit = a.m_friction * total;
          b.m_lowerLimit = -(b.m_friction * total);
          b.m_upperLimit = b.m_friction * total;
          const btScalar residual =
              torsional ? resolveConeFrictionConstraintRows(a, b) : cone_friction(a, b);
          residual2 = btMax(residual2, residual * residual);
          for (auto* c : {&a, &b}) {
            if (c->m_multiBodyA != nullptr) c->m_multiBodyA->setPosUpdated(false);
            if (c->m_multiBodyB != nullptr) c->m_multiBodyB->setPosUpdated(false);
          }
        }
      }
    } else {
      for (int j = 0; j < m_multiBodyFrictionContactConstraints.size(); j++) {
        btMultiBodySolverConstraint& f = m_multiBodyFrictionContactConstraints[j];
        const btScalar total = normal_impulse(f);
        if (total > 0) {
          f.m_lowerLimit = -(f.m_friction * total);
          f.m_upperLimit = f.m_friction * total;
          done(f, resolveSingleConstraintRowGeneric(f));
        }
      }
    }
    return residual2;
  }

  void convertContacts(btPersistentManifold** manifolds, int count,
                       const btContactSolverInfo& info) override {
    if (friction_directions >= 2 && !link_responses) {
      btMultiBodyConstraintSolver::convertContacts(manifolds, count, info);
      return;
    }
    velocities_ready_ = false;
    ++stamp_;
    count_contact_rows(manifolds, count);
    for (int i = 0; i < count; ++i) {
      btPersistentManifold* manifold = manifolds[i];
      if (btMultiBodyLinkCollider::upcast(manifold->getBody0()) == nullptr &&
          btMultiBodyLinkCollider::upcast(manifold->getBody1()) == nullptr) {
        convertContact(manifold, info);
      } else if (has_torsional_friction(*manifold)) {
        convertMultiBodyContact(manifold, info);
      } else {
        convert_multibody_contact(manifold, info);
      }
    }
    // The multibody constraints (servos, limits) and their warm start, as Bullet's convertContacts.
    for (int i = 0; i < m_tmpNumMultiBodyConstraints; i++) {
      btMultiBodyConstraint* c = m_tmpMultiBodyConstraints[i];
      m_data.m_solverBodyPool = &m_tmpSolverBodyPool;
      m_data.m_fixedBodyId = m_fixedBodyId;
      c->createConstraintRows(m_multiBodyNonContactConstraints, m_data, info);
    }
    for (int i = 0; i < m_multiBodyNonContactConstraints.size(); i++) {
      btMultiBodySolverConstraint& row = m_multiBodyNonContactConstraints[i];
      if ((info.m_solverMode & SOLVER_USE_ARTICULATED_WARMSTARTING) == 0) {
        row.m_appliedImpulse = 0;
        continue;
      }
      row.m_appliedImpulse = row.m_orgConstraint->getAppliedImpulse(row.m_orgDofIndex) *
                             info.m_articulatedWarmstartingFactor;
      if (row.m_appliedImpulse == 0) continue;
      if (btMultiBody* a = row.m_multiBodyA) {
        btScalar* dv = &m_data.m_deltaVelocitiesUnitImpulse[row.m_jacAindex];
        a->applyDeltaVeeMultiDof2(dv, row.m_appliedImpulse);
        applyDeltaVee(dv, row.m_appliedImpulse, row.m_deltaVelAindex, a->getNumDofs() + 6);
      }
      if (btMultiBody* b = row.m_multiBodyB) {
        btScalar* dv = &m_data.m_deltaVelocitiesUnitImpulse[row.m_jacBindex];
        b->applyDeltaVeeMultiDof2(dv, row.m_appliedImpulse);
        applyDeltaVee(dv, row.m_appliedImpulse, row.m_deltaVelBindex, b->getNumDofs() + 6);
      }
    }
  }

 private:
  // Bullet's resolveConeFrictionConstraintRows for two friction rows of a multibody contact, its
  // clip to the cone aside: Bullet takes the angle of the pair of impulses (an atan2) and puts
  // back its sine and cosine; the same point is the pair scaled by the cone's radius over their
  // length.
  btScalar cone_friction(btMultiBodySolverConstraint& a, btMultiBodySolverConstraint& b) {
    // The row's velocity change so far from each side; subtracted in turn, as Bullet does.
    auto side_velocity = [this](const btMultiBodySolverConstraint& c, int side) {
      const btMultiBody* mb = side == 0 ? c.m_multiBodyA : c.m_multiBodyB;
      const int id = side == 0 ? c.m_solverBodyIdA : c.m_solverBodyIdB;
      btScalar v = 0;
      if (mb != nullptr) {
        const int n = mb->getNumDofs() + 6;
        const int jac = side == 0 ? c.m_jacAindex : c.m_jacBindex;
        const int vel = side == 0 ? c.m_deltaVelAindex : c.m_deltaVelBindex;
        for (int i = 0; i < n; ++i)
          v += m_data.m_jacobians[jac + i] * m_data.m_deltaVelocities[vel + i];
      } else if (id >= 0) {
        btSolverBody& body = m_tmpSolverBodyPool[id];
        v += (side == 0 ? c.m_contactNormal1 : c.m_contactNormal2)
                 .dot(body.internalGetDeltaLinearVelocity()) +
             (side == 0 ? c.m_relpos1CrossNormal : c.m_relpos2CrossNormal)
                 .dot(body.internalGetDeltaAngularVelocity());
      }
      return v;
    };
    auto impulse = [&side_velocity](const btMultiBodySolverConstraint& c) {
      btScalar delta = c.m_rhs - btScalar(c.m_appliedImpulse) * c.m_cfm;
      const btScalar va = side_velocity(c, 0);
      const btScalar vb = side_velocity(c, 1);
      delta -= va * c.m_jacDiagABInv;
      delta -= vb * c.m_jacDiagABInv;
      return delta;
    };
    btScalar delta_b = impulse(b);
    const btScalar sum_b = btScalar(b.m_appliedImpulse) + delta_b;
    btScalar delta_a = impulse(a);
    const btScalar sum_a = btScalar(a.m_appliedImpulse) + delta_a;
    if (sum_a * sum_a + sum_b * sum_b >= a.m_lowerLimit * b.m_lowerLimit) {
      const btScalar length = btSqrt(sum_a * sum_a + sum_b * sum_b);
      // sin and cos of atan2(sum_a, sum_b); atan2(0, 0) = 0.
      const btScalar sine = length > 0 ? sum_a / length : 0;
      const btScalar cosine = length > 0 ? sum_b / length : 1;
      const btScalar clip_a = btFabs(a.m_lowerLimit * sine);
      const btScalar clip_b = btFabs(b.m_lowerLimit * cosine);
      auto clip = [](btMultiBodySolverConstraint& c, btScalar sum, btScalar limit,
                     btScalar& delta) {
        if (sum < -limit) {
          delta = -limit - c.m_appliedImpulse;
          c.m_appliedImpulse = -limit;
        } else if (sum > limit) {
          delta = limit - c.m_appliedImpulse;
          c.m_appliedImpulse = limit;
        } else {
          c.m_appliedImpulse = sum;
        }
      };
      clip(a, sum_a, clip_a, delta_a);
      clip(b, sum_b, clip_b, delta_b);
    } else {
      a.m_appliedImpulse = sum_a;
      b.m_appliedImpulse = sum_b;
    }
    for (auto [c, delta] : {std::pair{&a, delta_a}, std::pair{&b, delta_b}}) {
      for (int side = 0; side < 2; ++side) {
        btMultiBody* mb = side == 0 ? c->m_multiBodyA : c->m_multiBodyB;
        const int id = side == 0 ? c->m_solverBodyIdA : c->m_solverBodyIdB;
        if (mb != nullptr) {
          const int jac = side == 0 ? c->m_jacAindex : c->m_jacBindex;
          btScalar* dv = &m_data.m_deltaVelocitiesUnitImpulse[jac];
          applyDeltaVee(dv, delta, side == 0 ? c->m_deltaVelAindex : c->m_deltaVelBindex,
                        mb->getNumDofs() + 6);
          mb->applyDeltaVeeMultiDof2(dv, delta);  // Bullet's DIRECTLY_UPDATE_VELOCITY_...
        } else if (id >= 0) {
          btSolverBody& body = m_tmpSolverBodyPool[id];
          body.internalApplyImpulse(
              (side == 0 ? c->m_contactNormal1 : c->m_contactNormal2) * body.internalGetInvMass(),
              side == 0 ? c->m_angularComponentA : c->m_angularComponentB, delta);
        }
      }
    }
    return delta_a / a.m_jacDiagABInv + delta_b / b.m_jacDiagABInv;
  }

  // A link's six unit rows at its origin and their responses, for this step (stamp).
  struct LinkResponse {
    unsigned stamp = 0;
    int rows = 0;  // contact rows on the link this step
    btVector3 origin;
    std::vector<btScalar> jacobian, response;  // [6][dofs]: angular x, y, z, linear x, y, z
  };

  static bool has_torsional_friction(const btPersistentManifold& manifold) {
    for (int j = 0; j < manifold.getNumContacts(); ++j) {
      const btManifoldPoint& cp = manifold.getContactPoint(j);
      if (cp.m_combinedRollingFriction > 0 || cp.m_combinedSpinningFriction > 0) return true;
    }
    return false;
  }

  LinkResponse* link_response(const btMultiBody* body, int link) {
    if (!link_responses || body != body_) return nullptr;
    const auto i = static_cast<std::size_t>(link + 1);
    return i < links_.size() ? &links_[i] : nullptr;
  }

  // How many contact rows each of the robot's links gets this step (one body: the robot's).
  void count_contact_rows(btPersistentManifold** manifolds, int count) {
    body_ = nullptr;
    for (int i = 0; i < count && body_ == nullptr; ++i) {
      for (const btCollisionObject* o : {manifolds[i]->getBody0(), manifolds[i]->getBody1()}) {
        if (const auto* c = btMultiBodyLinkCollider::upcast(o)) body_ = c->m_multiBody;
      }
    }
    if (body_ == nullptr) return;
    links_.resize(static_cast<std::size_t>(body_->getNumLinks()) + 1);
    for (auto& l : links_) l.rows = 0;
    for (int i = 0; i < count; ++i) {
      const btPersistentManifold& m = *manifolds[i];
      int points = 0;
      for (int j = 0; j < m.getNumContacts(); ++j) {
        if (m.getContactPoint(j).getDistance() <= m.getContactProcessingThreshold()) ++points;
      }
      for (const btCollisionObject* o : {m.getBody0(), m.getBody1()}) {
        const auto* c = btMultiBodyLinkCollider::upcast(o);
        if (c == nullptr || c->m_multiBody != body_) continue;
        links_[static_cast<std::size_t>(c->m_link + 1)].rows += points * (1 + friction_directions);
      }
    }
  }

  // The row of `body`'s `link` for a unit impulse along `direction` at `point` (world): its
  // Jacobian and response M^-1 J^T, as Bullet computes them or from the link's six.
  void contact_row(btMultiBody* body, int link, const btVector3& point, const btVector3& direction,
                   btScalar* jacobian, btScalar* response) {
    const int n = body->getNumDofs() + 6;
    LinkResponse* r = link_response(body, link);
    if (r == nullptr || r->rows <= 6) {
      body->fillContactJacobianMultiDof(link, point, direction, jacobian, m_data.scratch_r,
                                        m_data.scratch_v, m_data.scratch_m);
      body->calcAccelerationDeltasMultiDof(jacobian, response, m_data.scratch_r, m_data.scratch_v);
      return;
    }
    const auto un = static_cast<std::size_t>(n);
    if (r->stamp != stamp_) {
      r->stamp = stamp_;
      r->origin =
          link < 0 ? body->getBasePos() : body->getLink(link).m_cachedWorldTransform.getOrigin();
      r->jacobian.resize(6 * un);
      r->response.resize(6 * un);
      for (int k = 0; k < 6; ++k) {
        btVector3 angular(0, 0, 0), linear(0, 0, 0);
        (k < 3 ? angular : linear)[k % 3] = 1;
        btScalar* jk = &r->jacobian[static_cast<std::size_t>(k) * un];
        body->fillConstraintJacobianMultiDof(link, r->origin, angular, linear, jk, m_data.scratch_r,
                                             m_data.scratch_v, m_data.scratch_m);
        body->calcAccelerationDeltasMultiDof(jk, &r->response[static_cast<std::size_t>(k) * un],
                                             m_data.scratch_r, m_data.scratch_v);
      }
    }
    const btVector3 moment = (point - r->origin).cross(direction);
    const btScalar c[6] = {moment.x(),    moment.y(),    moment.z(),
                           direction.x(), direction.y(), direction.z()};
    for (std::size_t i = 0; i < un; ++i) {
      btScalar j = 0, d = 0;
      for (std::size_t k = 0; k < 6; ++k) {
        j += c[k] * r->jacobian[k * un + i];
        d += c[k] * r->response[k * un + i];
      }
      jacobian[i] = j;
      response[i] = d;
    }
  }

  // Bullet's convertMultiBodyContact, with its rows from setup_row().
  void convert_multibody_contact(btPersistentManifold* manifold, const btContactSolverInfo& info) {
    const auto* fa = btMultiBodyLinkCollider::upcast(manifold->getBody0());
    const auto* fb = btMultiBodyLinkCollider::upcast(manifold->getBody1());
    btMultiBody* mba = fa != nullptr ? fa->m_multiBody : nullptr;
    btMultiBody* mbb = fb != nullptr ? fb->m_multiBody : nullptr;
    auto* object0 = const_cast<btCollisionObject*>(manifold->getBody0());
    auto* object1 = const_cast<btCollisionObject*>(manifold->getBody1());
    const int solver_body_a = mba != nullptr ? -1 : getOrInitSolverBody(*object0, info.m_timeStep);
    const int solver_body_b = mbb != nullptr ? -1 : getOrInitSolverBody(*object1, info.m_timeStep);
    auto init = [&](btMultiBodySolverConstraint& c, btManifoldPoint& cp) {
      c.m_orgConstraint = nullptr;
      c.m_orgDofIndex = -1;
      c.m_solverBodyIdA = solver_body_a;
      c.m_solverBodyIdB = solver_body_b;
      c.m_multiBodyA = mba;
      if (mba != nullptr) c.m_linkA = fa->m_link;
      c.m_multiBodyB = mbb;
      if (mbb != nullptr) c.m_linkB = fb->m_link;
      c.m_originalContactPoint = &cp;
    };
    for (int j = 0; j < manifold->getNumContacts(); j++) {
      btManifoldPoint& cp = manifold->getContactPoint(j);
      if (cp.getDistance() > manifold->getContactProcessingThreshold()) {
        cp.m_appliedImpulse = 0;  // no warm start from a contact that was not solved
        cp.m_prevRHS = 0;
        continue;
      }
      btScalar relaxation;
      const int friction_index = m_multiBodyNormalContactConstraints.size();
      btMultiBodySolverConstraint& normal =
          m_multiBodyNormalContactConstraints.expandNonInitializing();
      init(normal, cp);
      setup_row(normal, cp.m_normalWorldOnB, cp, info, relaxation, false);
      normal.m_frictionIndex = m_multiBodyFrictionContactConstraints.size();
      auto add_friction = [&](const btVector3& direction) {
        btMultiBodySolverConstraint& f =
            m_multiBodyFrictionContactConstraints.expandNonInitializing();
        init(f, cp);
        f.m_frictionIndex = friction_index;
        setup_row(f, direction, cp, info, relaxation, true);
      };
      if (friction_directions >= 2) {
        btPlaneSpace1(cp.m_normalWorldOnB, cp.m_lateralFrictionDir1, cp.m_lateralFrictionDir2);
        cp.m_lateralFrictionDir1.normalize();
        cp.m_lateralFrictionDir2.normalize();
        applyAnisotropicFriction(object0, cp.m_lateralFrictionDir1,
                                 btCollisionObject::CF_ANISOTROPIC_FRICTION);
        applyAnisotropicFriction(object1, cp.m_lateralFrictionDir1,
                                 btCollisionObject::CF_ANISOTROPIC_FRICTION);
        add_friction(cp.m_lateralFrictionDir1);
        applyAnisotropicFriction(object0, cp.m_lateralFrictionDir2,
                                 btCollisionObject::CF_ANISOTROPIC_FRICTION);
        applyAnisotropicFriction(object1, cp.m_lateralFrictionDir2,
                                 btCollisionObject::CF_ANISOTROPIC_FRICTION);
        add_friction(cp.m_lateralFrictionDir2);
        if ((info.m_solverMode & SOLVER_USE_2_FRICTION_DIRECTIONS) &&
            (info.m_solverMode & SOLVER_DISABLE_VELOCITY_DEPENDENT_FRICTION_DIRECTION)) {
          cp.m_contactPointFlags |= BT_CONTACT_FLAG_LATERAL_FRICTION_INITIALIZED;
        }
      } else {
        cp.m_lateralFrictionDir1 = friction_direction(*manifold, cp, fa, fb);
        cp.m_lateralFrictionDir2 = cp.m_normalWorldOnB.cross(cp.m_lateralFrictionDir1);
        add_friction(cp.m_lateralFrictionDir1);
      }
    }
  }

  // Bullet's setupMultiBodyContactConstraint, with the rows from contact_row().
  void setup_row(btMultiBodySolverConstraint& c, const btVector3& normal, btManifoldPoint& cp,
                 const btContactSolverInfo& info, btScalar& relaxation, bool is_friction) {
    btMultiBody* mba = c.m_multiBodyA;
    btMultiBody* mbb = c.m_multiBodyB;
    const btVector3& pos1 = cp.getPositionWorldOnA();
    const btVector3& pos2 = cp.getPositionWorldOnB();
    btSolverBody* body_a = mba != nullptr ? nullptr : &m_tmpSolverBodyPool[c.m_solverBodyIdA];
    btSolverBody* body_b = mbb != nullptr ? nullptr : &m_tmpSolverBodyPool[c.m_solverBodyIdB];
    btRigidBody* rb0 = mba != nullptr ? nullptr : body_a->m_originalBody;
    btRigidBody* rb1 = mbb != nullptr ? nullptr : body_b->m_originalBody;
    btVector3 rel_pos1(0, 0, 0), rel_pos2(0, 0, 0);
    if (body_a != nullptr) rel_pos1 = pos1 - body_a->getWorldTransform().getOrigin();
    if (body_b != nullptr) rel_pos2 = pos2 - body_b->getWorldTransform().getOrigin();
    relaxation = info.m_sor;
    const btScalar inv_dt = btScalar(1) / info.m_timeStep;
    btScalar cfm, erp;
    if (is_friction) {
      cfm = info.m_frictionCFM;
      erp = info.m_frictionERP;
    } else {
      cfm = info.m_globalCfm;
      erp = info.m_erp2;
      if ((cp.m_contactPointFlags & BT_CONTACT_FLAG_HAS_CONTACT_CFM) ||
          (cp.m_contactPointFlags & BT_CONTACT_FLAG_HAS_CONTACT_ERP)) {
        if (cp.m_contactPointFlags & BT_CONTACT_FLAG_HAS_CONTACT_CFM) cfm = cp.m_contactCFM;
        if (cp.m_contactPointFlags & BT_CONTACT_FLAG_HAS_CONTACT_ERP) erp = cp.m_contactERP;
      } else if (cp.m_contactPointFlags & BT_CONTACT_FLAG_CONTACT_STIFFNESS_DAMPING) {
        btScalar denom =
            info.m_timeStep * cp.m_combinedContactStiffness1 + cp.m_combinedContactDamping1;
        if (denom < SIMD_EPSILON) denom = SIMD_EPSILON;
        cfm = btScalar(1) / denom;
        erp = (info.m_timeStep * cp.m_combinedContactStiffness1) / denom;
      }
    }
    cfm *= inv_dt;
    auto side = [&](btMultiBody* mb, int link, const btVector3& pos, const btVector3& n,
                    int& velocity_index, int& jacobian_index) {
      const btVector3 origin =
          link < 0 ? mb->getBasePos() : mb->getLink(link).m_cachedWorldTransform.getOrigin();
      const int ndof = mb->getNumDofs() + 6;
      velocity_index = mb->getCompanionId();
      if (velocity_index < 0) {
        velocity_index = m_data.m_deltaVelocities.size();
        mb->setCompanionId(velocity_index);
        m_data.m_deltaVelocities.resize(m_data.m_deltaVelocities.size() + ndof);
      }
      jacobian_index = m_data.m_jacobians.size();
      m_data.m_jacobians.resize(m_data.m_jacobians.size() + ndof);
      m_data.m_deltaVelocitiesUnitImpulse.resize(m_data.m_deltaVelocitiesUnitImpulse.size() + ndof);
      contact_row(mb, link, pos, n, &m_data.m_jacobians[jacobian_index],
                  &m_data.m_deltaVelocitiesUnitImpulse[jacobian_index]);
      return pos - origin;
    };
    if (mba != nullptr) {
      rel_pos1 = side(mba, c.m_linkA, pos1, normal, c.m_deltaVelAindex, c.m_jacAindex);
      c.m_relpos1CrossNormal = rel_pos1.cross(normal);
      c.m_contactNormal1 = normal;
    } else {
      c.m_relpos1CrossNormal = rel_pos1.cross(normal);
      c.m_contactNormal1 = normal;
      c.m_angularComponentA = rb0 != nullptr ? rb0->getInvInertiaTensorWorld() *
                                                   c.m_relpos1CrossNormal * rb0->getAngularFactor()
                                             : btVector3(0, 0, 0);
    }
    if (mbb != nullptr) {
      rel_pos2 = side(mbb, c.m_linkB, pos2, -normal, c.m_deltaVelBindex, c.m_jacBindex);
      c.m_relpos2CrossNormal = -rel_pos2.cross(normal);
      c.m_contactNormal2 = -normal;
    } else {
      const btVector3 torque_axis = rel_pos2.cross(normal);
      c.m_relpos2CrossNormal = -torque_axis;
      c.m_contactNormal2 = -normal;
      c.m_angularComponentB =
          rb1 != nullptr ? rb1->getInvInertiaTensorWorld() * -torque_axis * rb1->getAngularFactor()
                         : btVector3(0, 0, 0);
    }
    {
      btScalar denom0 = 0, denom1 = 0;
      if (mba != nullptr) {
        denom0 = dot_n(&m_data.m_jacobians[c.m_jacAindex],
                       &m_data.m_deltaVelocitiesUnitImpulse[c.m_jacAindex], mba->getNumDofs() + 6);
      } else if (rb0 != nullptr) {
        denom0 = rb0->getInvMass() + normal.dot(c.m_angularComponentA.cross(rel_pos1));
      }
      if (mbb != nullptr) {
        denom1 = dot_n(&m_data.m_jacobians[c.m_jacBindex],
                       &m_data.m_deltaVelocitiesUnitImpulse[c.m_jacBindex], mbb->getNumDofs() + 6);
      } else if (rb1 != nullptr) {
        denom1 = rb1->getInvMass() + normal.dot((-c.m_angularComponentB).cross(rel_pos2));
      }
      const btScalar d = denom0 + denom1 + cfm;
      c.m_jacDiagABInv = d > SIMD_EPSILON ? relaxation / d : btScalar(0);
    }
    btScalar restitution = 0;
    btScalar distance = 0;
    if (!is_friction) {
      distance = cp.getDistance() + info.m_linearSlop;
    } else if (cp.m_contactPointFlags & BT_CONTACT_FLAG_FRICTION_ANCHOR) {
      distance = (cp.getPositionWorldOnA() - cp.getPositionWorldOnB()).dot(normal);
    }
    // A rigid body's velocity at the contact along its normal, with this step's forces applied.
    const auto rigid_velocity = [&](const btRigidBody* rb, const btVector3& rel_pos,
                                    const btVector3& contact_normal) {
      return (rb->getVelocityInLocalPoint(rel_pos) +
              (rb->getTotalTorque() * rb->getInvInertiaTensorWorld() * info.m_timeStep)
                  .cross(rel_pos) +
              rb->getTotalForce() * rb->getInvMass() * info.m_timeStep)
          .dot(contact_normal);
    };
    btScalar rel_vel = 0;
    if (mba != nullptr) {
      rel_vel = dot_n(mba->getVelocityVector(), &m_data.m_jacobians[c.m_jacAindex],
                      mba->getNumDofs() + 6, rel_vel);
    } else if (rb0 != nullptr) {
      rel_vel += rigid_velocity(rb0, rel_pos1, c.m_contactNormal1);
    }
    if (mbb != nullptr) {
      rel_vel = dot_n(mbb->getVelocityVector(), &m_data.m_jacobians[c.m_jacBindex],
                      mbb->getNumDofs() + 6, rel_vel);
    } else if (rb1 != nullptr) {
      rel_vel += rigid_velocity(rb1, rel_pos2, c.m_contactNormal2);
    }
    c.m_friction = cp.m_combinedFriction;
    if (!is_friction) {
      restitution =
          restitutionCurve(rel_vel, cp.m_combinedRestitution, info.m_restitutionVelocityThreshold);
      if (restitution <= 0) restitution = 0;
    }
    {
      btScalar position_error = 0;
      btScalar velocity_error = restitution - rel_vel;
      if (is_friction) {
        position_error = -distance * erp / info.m_timeStep;
      } else if (distance > 0) {
        velocity_error -= distance / info.m_timeStep;
      } else {
        position_error = -distance * erp / info.m_timeStep;
      }
      const btScalar penetration_impulse = position_error * c.m_jacDiagABInv;
      const btScalar velocity_impulse = velocity_error * c.m_jacDiagABInv;
      c.m_rhs = penetration_impulse + velocity_impulse;
      c.m_rhsPenetration = 0;
      if (is_friction) {
        c.m_lowerLimit = -c.m_friction;
        c.m_upperLimit = c.m_friction;
      } else {
        c.m_lowerLimit = 0;
        c.m_upperLimit = 1e10f;
      }
      c.m_cfm = cfm * c.m_jacDiagABInv;
    }
    c.m_appliedPushImpulse = 0;  // (Bullet leaves it unset when warm-starting; it is not used)
    if ((info.m_solverMode & SOLVER_USE_ARTICULATED_WARMSTARTING) == 0) {
      c.m_appliedImpulse = 0;
      return;
    }
    if (btFabs(cp.m_prevRHS) > 1e-5 && cp.m_prevRHS < 2 * c.m_rhs && c.m_rhs < 2 * cp.m_prevRHS) {
      c.m_appliedImpulse = is_friction ? 0
                                       : cp.m_appliedImpulse / cp.m_prevRHS * c.m_rhs *
                                             info.m_articulatedWarmstartingFactor;
      if (c.m_appliedImpulse < 0) c.m_appliedImpulse = 0;
    } else {
      c.m_appliedImpulse = 0;
    }
    if (c.m_appliedImpulse == 0) return;
    const btScalar impulse = c.m_appliedImpulse;
    if (mba != nullptr) {
      btScalar* dv = &m_data.m_deltaVelocitiesUnitImpulse[c.m_jacAindex];
      mba->applyDeltaVeeMultiDof2(dv, impulse);
      applyDeltaVee(dv, impulse, c.m_deltaVelAindex, mba->getNumDofs() + 6);
    } else if (rb0 != nullptr) {
      body_a->internalApplyImpulse(
          c.m_contactNormal1 * body_a->internalGetInvMass() * rb0->getLinearFactor(),
          c.m_angularComponentA, impulse);
    }
    if (mbb != nullptr) {
      btScalar* dv = &m_data.m_deltaVelocitiesUnitImpulse[c.m_jacBindex];
      mbb->applyDeltaVeeMultiDof2(dv, impulse);
      applyDeltaVee(dv, impulse, c.m_deltaVelBindex, mbb->getNumDofs() + 6);
    } else if (rb1 != nullptr) {
      body_b->internalApplyImpulse(
          -c.m_contactNormal2 * body_b->internalGetInvMass() * rb1->getLinearFactor(),
          -c.m_angularComponentB, -impulse);
    }
  }

  btVector3 friction_direction(const btPersistentManifold& manifold, const btManifoldPoint& cp,
                               const btMultiBodyLinkCollider* fa,
                               const btMultiBodyLinkCollider* fb) {
    const btVector3& n = cp.m_normalWorldOnB;
    auto in_plane = [&n](const btVector3& d) {
      const btVector3 t = d - n * n.dot(d);
      return t.length2() > 1e-12 ? t.normalized() : btVector3(0, 0, 0);
    };
    // A pad's own direction (the floor is never a pad; of two pads, the first's).
    for (int side = 0; side < 2; ++side) {
      const btCollisionObject* object = side == 0 ? manifold.getBody0() : manifold.getBody1();
      const ShapeInfo* shape = shape_info(object, side == 0 ? cp.m_index0 : cp.m_index1);
      if (shape == nullptr || shape->pad < 0) continue;
      const btVector3 t = in_plane(object->getWorldTransform().getBasis() * shape->friction_axis);
      if (t.length2() > 0) return t;
    }
    // Otherwise along the sliding velocity, as a single friction direction classically is.
    const btVector3 v =
        point_velocity(fa, cp.getPositionWorldOnA()) - point_velocity(fb, cp.getPositionWorldOnB());
    const btVector3 t = v - n * n.dot(v);
    if (t.length2() > 1e-6) return t.normalized();  // faster than a millimetre per second
    btVector3 d1, d2;
    btPlaneSpace1(n, d1, d2);
    return d1.normalized();
  }

  btVector3 point_velocity(const btMultiBodyLinkCollider* collider, const btVector3& point) {
    if (collider == nullptr) return btVector3(0, 0, 0);  // the floor
    const btMultiBody* body = collider->m_multiBody;
    if (!velocities_ready_ || velocities_body_ != body) {
      const auto n = static_cast<std::size_t>(body->getNumLinks()) + 1;
      omega_.resize(n);
      velocity_.resize(n);
      body->compTreeLinkVelocities(omega_.data(), velocity_.data());
      velocities_body_ = body;
      velocities_ready_ = true;
    }
    const int link = collider->m_link;
    const auto i = static_cast<std::size_t>(link + 1);
    const btVector3 w = body->localDirToWorld(link, omega_[i]);
    const btVector3 v = body->localDirToWorld(link, velocity_[i]);
    return v + w.cross(point - collider->getWorldTransform().getOrigin());
  }

  bool velocities_ready_ = false;
  const btMultiBody* velocities_body_ = nullptr;
  std::vector<btVector3> omega_, velocity_;
  unsigned stamp_ = 0;
  const btMultiBody* body_ = nullptr;  // the robot's, this step
  std::vector<LinkResponse> links_;    // per link + 1
};

// A joint's servo row and its limit rows, as Bullet's btMultiBodyJointMotor and
// btMultiBodyJointLimitConstraint (3.24) make them, but on one body: Bullet's name the multibody as
// both body A (the joint's link) and body B (its parent, whose Jacobian part is all zeros), and
// every row then costs two passes over the tree in the solver's set-up (M^-1 J^T for each side)
// and twice the work in each iteration, the second pass for nothing. With no body B the rows, and
// so the physics, are the same to the bit (a zero Jacobian adds exact zeros), at half the cost.
// Body B is the solver's fixed body, as for a contact with the floor.
class JointRow : public btMultiBodyConstraint {
 public:
  // two_body: as Bullet's own (WorldOptions::two_body_joint_rows, to measure the difference).
  JointRow(btMultiBody* body, int link, int rows, int type, bool two_body)
      : btMultiBodyConstraint(body, two_body ? body : nullptr, link, body->getLink(link).m_parent,
                              rows, true, type) {}

  void finalizeMultiDof() override {
    allocateJacobiansMultiDof();
    const int dof = 6 + m_bodyA->getLink(m_linkA).m_dofOffset;
    // Row 0 pushes the joint forward (a motor, a lower bound), row 1 back (an upper bound: Bullet
    // puts its -1 in body B's part).
    for (int row = 0; row < getNumRows(); ++row) {
      if (row == 0) {
        jacobianA(row)[dof] = 1;
      } else if (m_bodyB != nullptr) {
        jacobianB(row)[dof] = -1;
      } else {
        jacobianA(row)[dof] = -1;
      }
    }
    m_numDofsFinalized = m_jacSizeBoth;
  }
  // The island of the joint's link, or of the nearest link above it with a collider (Bullet's
  // asked body B, the parent, when the link has none: a slider without boxes).
  int getIslandIdA() const override {
    for (int link = m_linkA;; link = m_bodyA->getLink(link).m_parent) {
      const btMultiBodyLinkCollider* collider =
          link < 0 ? m_bodyA->getBaseCollider() : m_bodyA->getLink(link).m_collider;
      if (collider != nullptr) return collider->getIslandTag();
      if (link < 0) return -1;
    }
  }
  int getIslandIdB() const override { return getIslandIdA(); }
  void debugDraw(btIDebugDraw*) override {}

 protected:
  // One row on the joint's own dof; its world axis as Bullet's motor and limit set it.
  btMultiBodySolverConstraint& add_row(btMultiBodyConstraintArray& rows,
                                       btMultiBodyJacobianData& data,
                                       const btContactSolverInfo& info, int row, btScalar lower,
                                       btScalar upper, btScalar direction, btScalar* rel_vel,
                                       bool rhs_given, btScalar rhs) {
    btMultiBodySolverConstraint& r = rows.expandNonInitializing();
    if (m_bodyB == nullptr) {
      r.m_solverBodyIdA = -1;
      r.m_solverBodyIdB = data.m_fixedBodyId;
    }
    const btVector3 zero(0, 0, 0);
    btScalar* jacobian_b = m_bodyB != nullptr ? jacobianB(row) : nullptr;
    const btScalar v =
        fillMultiBodyConstraint(r, data, jacobianA(row), jacobian_b, zero, zero, zero, zero, 0,
                                info, lower, upper, false, 1, false, rhs_given ? rhs : 0);
    if (rel_vel != nullptr) *rel_vel = v;
    r.m_orgConstraint = this;
    r.m_orgDofIndex = row;
    const auto& link = m_bodyA->getLink(m_linkA);
    const btQuaternion rot = link.m_cachedWorldTransform.getRotation();
    if (link.m_jointType == btMultibodyLink::ePrismatic) {
      const btVector3 axis = direction * quatRotate(rot, link.m_axes[0].m_bottomVec);
      r.m_contactNormal1 = axis;
      r.m_contactNormal2 = -axis;
      r.m_relpos1CrossNormal.setZero();
      r.m_relpos2CrossNormal.setZero();
    } else {
      const btVector3 axis = direction * quatRotate(rot, link.m_axes[0].m_topVec);
      r.m_contactNormal1.setZero();
      r.m_contactNormal2.setZero();
      r.m_relpos1CrossNormal = axis;
      r.m_relpos2CrossNormal = -axis;
    }
    return r;
  }
};

// btMultiBodyJointMotor's row: velocity target (kd), position target (kp, erp 1), impulse limit.
class JointMotor final : public JointRow {
 public:
  JointMotor(btMultiBody* body, int link, btScalar max_impulse, bool two_body)
      : JointRow(body, link, 1, MULTIBODY_CONSTRAINT_1DOF_JOINT_MOTOR, two_body) {
    m_maxAppliedImpulse = max_impulse;
  }
  void setVelocityTarget(btScalar velocity, btScalar kd) {
    velocity_ = velocity;
    kd_ = kd;
  }
  void setPositionTarget(btScalar position, btScalar kp) {
    position_ = position;
    kp_ = kp;
  }

  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override {
    if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
    if (m_numDofsFinalized != m_jacSizeBoth || m_maxAppliedImpulse == 0.f) return;
    const btScalar q = m_bodyA->getJointPosMultiDof(m_linkA)[0];
    const btScalar v = m_bodyA->getJointVelMultiDof(m_linkA)[0];
    const btScalar rhs = kp_ * (position_ - q) / info.m_timeStep + v + kd_ * (velocity_ - v);
    add_row(rows, data, info, 0, -m_maxAppliedImpulse, m_maxAppliedImpulse, 1, nullptr, true, rhs);
  }

 private:
  btScalar velocity_ = 0, position_ = 0, kd_ = 1, kp_ = 0;
};

// btMultiBodyJointLimitConstraint's rows, a row per bound the joint is past; or, `speculative`,
// within `margin` of (a row then lets the joint close the gap in the step and no more). Bullet's
// makes a row only once the joint is past its bound, so a joint resting on it loses its row
// whenever it rises a hair off it, and for that step nothing holds it: with an explicit servo
// (nothing in the solver holds the joint) an elbow on its stop fell at 0.65 rad/s for a step,
// every 17 steps. A motor row holds its joint, and keeps Bullet's rows.
class JointLimit final : public JointRow {
 public:
  JointLimit(btMultiBody* body, int link, btScalar lower, btScalar upper, bool speculative,
             bool two_body)
      : JointRow(body, link, 2, MULTIBODY_CONSTRAINT_LIMIT, two_body),
        lower_(lower),
        upper_(upper),
        speculative_(speculative) {
    m_maxAppliedImpulse = 100;  // Bullet's default for its limit, in N m s per step
  }
  void set_margin(double margin) { margin_ = speculative_ ? margin : 0.0; }

  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override {
    if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
    const btScalar q = m_bodyA->getJointPos(m_linkA);
    setPosition(0, q - lower_);
    setPosition(1, upper_ - q);
    for (int row = 0; row < getNumRows(); row++) {
      const btScalar gap = getPosition(row);  // > 0: short of the bound
      if (gap > margin_) continue;
      const btScalar direction = row ? -1 : 1;
      btScalar rel_vel = 0;
      btMultiBodySolverConstraint& r =
          add_row(rows, data, info, row, 0, m_maxAppliedImpulse, direction, &rel_vel, false, 0);
      // As Bullet's (the joint's Jacobian is +1 on both rows, rel_vel its speed).
      btScalar position_error = 0;
      btScalar velocity_error = -rel_vel;
      const bool combined = !info.m_splitImpulse || gap > info.m_splitImpulsePenetrationThreshold;
      const btScalar erp = combined ? info.m_erp : info.m_erp2;
      if (gap > 0) {
        velocity_error = -gap / info.m_timeStep;  // Bullet's, for the rows it never makes
        if (speculative_) velocity_error = -rel_vel - gap / info.m_timeStep;
      } else {
        position_error = -gap * erp / info.m_timeStep;
      }
      const btScalar position_impulse = position_error * r.m_jacDiagABInv;
      const btScalar velocity_impulse = velocity_error * r.m_jacDiagABInv;
      if (combined) {
        r.m_rhs = position_impulse + velocity_impulse;
        r.m_rhsPenetration = 0;
      } else {
        r.m_rhs = velocity_impulse;
        r.m_rhsPenetration = position_impulse;
      }
    }
  }

 private:
  btScalar lower_, upper_;
  bool speculative_;
  double margin_ = 0.0;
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
  // WorldOptions::sphere_box_contacts (before the dispatcher, which holds them).
  btSphereBoxCollisionAlgorithm::CreateFunc sphere_box, box_sphere;
  btCollisionDispatcher dispatcher{&config};
  // Exact AABBs: btDbvtBroadphase keeps a pair while its proxies' AABBs fattened by 5 cm overlap,
  // which for a robot half a metre tall is most of them (257 pairs in the narrowphase each step
  // standing, 67 with this one); thirty proxies make its n^2 sweep cheap.
  btSimpleBroadphase broadphase;
  Solver solver;
  // World::hold: the base's centre of mass pose held, and the pose a step ago (its velocity by
  // difference: the frames of Bullet's base velocities differ between versions).
  Eigen::Isometry3d hold_pose = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d hold_previous = Eigen::Isometry3d::Identity();
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::unique_ptr<btMultiBody> body;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  std::unique_ptr<btCollisionShape> floor_shape;
  std::unique_ptr<btCollisionObject> floor;
  SelfCollisionFilter self_filter;
  std::deque<ShapeInfo> shape_infos;             // each child shape's, by its user pointer
  std::vector<std::vector<char>> allowed_links;  // [link][link]: may touch each other

  // Description link index -> Bullet link index (-1: base). Links without a Bullet body of their
  // own (fixed to a parent: massless ones such as the IMU frame, with merge_fixed_links any) map
  // to -2 and are part of their owner's.
  std::vector<int> bullet_link;
  // Per description link: the link whose Bullet body carries it (itself if it has one), and its
  // frame in that link's frame.
  std::vector<int> owner;
  std::vector<Eigen::Isometry3d> in_owner;
  // Per description link with a Bullet body: that body's centre of mass in the link's frame (its
  // own, or with merged links the combined one): Bullet's link frame sits there.
  std::vector<Eigen::Vector3d> body_com;
  // Bullet link index + 1 -> description link index.
  std::vector<int> desc_link;
  std::vector<int> motor_bullet_link;  // per motor
  // Per motor, owned by `constraints`; null for a servo driven by an explicit torque
  // (WorldOptions::servo_model), whose loop gain comes from `servo_inertia` (kg m^2, the joint's
  // free inertia: 1 / (M^-1)_kk, refreshed every kServoInertiaEvery steps).
  std::vector<JointMotor*> motors;
  std::vector<double> servo_inertia;
  std::vector<btScalar> unit_force, unit_response;
  btAlignedObjectArray<btScalar> scratch_r;
  btAlignedObjectArray<btVector3> scratch_v;
  btAlignedObjectArray<btMatrix3x3> scratch_mat;
  // Joint limits per motor (null for continuous joints), owned by `constraints`. A limit
  // constraint costs two solver rows every step, near its limit or not, and the rows dominate
  // the step: it is in the world only while the joint is close to a limit.
  std::vector<JointLimit*> limits;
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

std::string parse_model(std::string_view spec, WorldOptions& options) {
  while (!spec.empty()) {
    const auto comma = spec.find(',');
    const std::string_view item = spec.substr(0, comma);
    spec = comma == std::string_view::npos ? std::string_view{} : spec.substr(comma + 1);
    if (item.empty() || item == "default") continue;
    if (item == "classic") {
      // The model before merged fixed links, sphere-box pads and the solver's own rows.
      options.two_body_joint_rows = true;
      options.link_contact_responses = false;
      options.bullet_friction_cone = true;
      options.merge_fixed_links = false;
      options.sphere_box_contacts = false;
      continue;
    }
    const auto eq = item.find('=');
    const std::string key(item.substr(0, eq));
    const std::string value(eq == std::string_view::npos ? "" : item.substr(eq + 1));
    char* end = nullptr;
    const double number = std::strtod(value.c_str(), &end);
    const bool is_number =
        !value.empty() && end != nullptr && *end == '\0' && std::isfinite(number);
    if (key == "servo") {
      if (value == "row") {
        options.servo_model = WorldOptions::ServoModel::kConstraint;
      } else if (value == "legs") {
        options.servo_model = WorldOptions::ServoModel::kTorqueOffLegs;
      } else if (value == "torque") {
        options.servo_model = WorldOptions::ServoModel::kTorque;
      } else {
        return "servo=" + value + ": not row, legs or torque";
      }
    } else if (key == "merge") {
      if (value.empty() || value == "1") {
        options.merge_fixed_links = true;
      } else if (value == "0") {
        options.merge_fixed_links = false;
      } else {
        return "merge=" + value + ": not 0 or 1";
      }
    } else if (key == "cone" && (value == "bullet" || value == "sqrt")) {
      options.bullet_friction_cone = value == "bullet";
    } else if (key == "responses" && (value == "bullet" || value == "link")) {
      options.link_contact_responses = value == "link";
    } else if (key == "pads" && (value == "gjk" || value == "sphere-box")) {
      options.sphere_box_contacts = value == "sphere-box";
    } else if (key == "rows" && (value == "bullet" || value == "one-body")) {
      options.two_body_joint_rows = value == "bullet";
    } else if (key == "friction" && (value == "1" || value == "2")) {
      options.friction_directions = value == "1" ? 1 : 2;
    } else if (key == "gain" && is_number && number > 0.0 && number <= 2.0) {
      options.torque_servo_gain = number;
    } else if (key == "loop" && is_number && number > 0.0 && number <= 1.0) {
      options.servo_gain = number;
    } else if (key == "rate" && is_number && number >= 100.0 && number <= 10000.0) {
      options.step = 1.0 / number;
    } else if (key == "iterations" && is_number && number >= 1 && number <= 1000 &&
               number == std::floor(number)) {
      options.solver_iterations = static_cast<int>(number);
    } else {
      return "'" + std::string(item) +
             "': not default, classic, servo=row|legs|torque, gain=(0,2], merge[=0|1], "
             "friction=1|2, "
             "rows=bullet|one-body, responses=bullet|link, cone=bullet|sqrt, pads=gjk|sphere-box, "
             "rate=[100,10000], iterations=[1,1000] or loop=(0,1]";
    }
  }
  return {};
}

std::string describe_model(const WorldOptions& o) {
  const WorldOptions d;
  std::string out;
  auto add = [&out](const std::string& item) { out += (out.empty() ? "" : ",") + item; };
  char number[32];
  if (o.servo_model != d.servo_model) {
    add(o.servo_model == WorldOptions::ServoModel::kConstraint      ? "servo=row"
        : o.servo_model == WorldOptions::ServoModel::kTorqueOffLegs ? "servo=legs"
                                                                    : "servo=torque");
  }
  if (o.servo_model != WorldOptions::ServoModel::kConstraint &&
      o.torque_servo_gain != d.torque_servo_gain) {
    std::snprintf(number, sizeof number, "gain=%g", o.torque_servo_gain);
    add(number);
  }
  if (o.two_body_joint_rows != d.two_body_joint_rows) {
    add(o.two_body_joint_rows ? "rows=bullet" : "rows=one-body");
  }
  if (o.bullet_friction_cone != d.bullet_friction_cone) {
    add(o.bullet_friction_cone ? "cone=bullet" : "cone=sqrt");
  }
  if (o.link_contact_responses != d.link_contact_responses) {
    add(o.link_contact_responses ? "responses=link" : "responses=bullet");
  }
  if (o.sphere_box_contacts != d.sphere_box_contacts) {
    add(o.sphere_box_contacts ? "pads=sphere-box" : "pads=gjk");
  }
  if (o.merge_fixed_links != d.merge_fixed_links) add(o.merge_fixed_links ? "merge" : "merge=0");
  if (o.friction_directions != d.friction_directions) {
    add("friction=" + std::to_string(o.friction_directions));
  }
  if (o.step != d.step) {
    std::snprintf(number, sizeof number, "rate=%g", 1.0 / o.step);
    add(number);
  }
  if (o.solver_iterations != d.solver_iterations) {
    add("iterations=" + std::to_string(o.solver_iterations));
  }
  if (o.servo_gain != d.servo_gain) {
    std::snprintf(number, sizeof number, "loop=%g", o.servo_gain);
    add(number);
  }
  return out.empty() ? "default" : out;
}

World::World(const robot::Description& d, WorldOptions o)
    : description_(d), options_(o), impl_(std::make_unique<Impl>()), rng_(o.seed) {}

World::~World() {
  if (impl_ && impl_->world) {
    for (auto* c : impl_->motors) {
      if (c != nullptr) impl_->world->removeMultiBodyConstraint(c);
    }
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
  if (options.friction_directions != 1 && options.friction_directions != 2) {
    return make_error("friction_directions " + std::to_string(options.friction_directions) +
                      " is not 1 or 2");
  }
  if (!(options.torque_servo_gain > 0.0 && options.torque_servo_gain <= 2.0)) {
    return make_error("torque_servo_gain " + std::to_string(options.torque_servo_gain) +
                      " is outside (0, 2]");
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

  if (options_.sphere_box_contacts) {
    im.box_sphere.m_swapped = true;
    im.dispatcher.registerCollisionCreateFunc(SPHERE_SHAPE_PROXYTYPE, BOX_SHAPE_PROXYTYPE,
                                              &im.sphere_box);
    im.dispatcher.registerCollisionCreateFunc(BOX_SHAPE_PROXYTYPE, SPHERE_SHAPE_PROXYTYPE,
                                              &im.box_sphere);
  }
  support_pads_ = robot::support_sensors(description_);
  foot_links_.assign(description_.links().size(), false);
  for (int id : support_pads_)
    foot_links_[static_cast<std::size_t>(description_.sensors()[id].link)] = true;
  im.solver.friction_directions = options_.friction_directions;
  im.solver.link_responses = options_.link_contact_responses;
  im.solver.bullet_cone = options_.bullet_friction_cone;
  if (options_.friction_directions < 2) {
    im.world->getSolverInfo().m_solverMode &= ~SOLVER_USE_2_FRICTION_DIRECTIONS;
  }

  // Breadth-first from the root, so every Bullet parent index precedes its children. A link fixed
  // to its parent without mass (the IMU frame), or with merge_fixed_links any fixed link, has no
  // Bullet body of its own: it is part of its owner's.
  im.bullet_link.assign(links.size(), -2);
  im.owner.assign(links.size(), 0);
  im.in_owner.assign(links.size(), Eigen::Isometry3d::Identity());
  std::vector<int> order;  // description link indices of Bullet links, in Bullet order
  std::deque<int> queue{0};
  im.bullet_link[0] = -1;
  while (!queue.empty()) {
    int l = queue.front();
    queue.pop_front();
    for (int j : links[l].child_joints) {
      int c = joints[j].child_link;
      const bool massless = links[c].inertial.mass <= 0.0;
      if (massless && joints[j].type != robot::JointType::kFixed) {
        return make_error("link '" + links[c].name + "' moves on joint '" + joints[j].name +
                          "' but has no mass");
      }
      if (joints[j].type == robot::JointType::kFixed && (massless || options_.merge_fixed_links)) {
        im.owner[c] = im.owner[l];
        im.in_owner[c] = im.in_owner[l] * joints[j].origin;
      } else {
        im.owner[c] = c;
        im.bullet_link[c] = static_cast<int>(order.size());
        order.push_back(c);
      }
      queue.push_back(c);
    }
  }
  im.desc_link.assign(order.size() + 1, 0);
  im.desc_link[0] = 0;
  for (std::size_t i = 0; i < order.size(); ++i) im.desc_link[i + 1] = order[i];

  // Each Bullet body's mass, centre of mass and inertia (about it, its owner's axes): its own
  // link's, or with merged links the combination (parallel axes).
  struct BodyInertial {
    double mass = 0.0;
    Eigen::Vector3d com = Eigen::Vector3d::Zero();
    Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
    int links = 0;
  };
  std::vector<BodyInertial> bodies(links.size());
  for (std::size_t l = 0; l < links.size(); ++l) {
    const auto& in = links[l].inertial;
    if (in.mass <= 0.0) continue;
    auto& b = bodies[im.owner[l]];
    b.mass += in.mass;
    b.com += in.mass * (im.in_owner[l] * in.com);
    ++b.links;
  }
  for (auto& b : bodies) {
    if (b.mass > 0.0) b.com /= b.mass;
  }
  for (std::size_t l = 0; l < links.size(); ++l) {
    const auto& in = links[l].inertial;
    if (in.mass <= 0.0) continue;
    auto& b = bodies[im.owner[l]];
    const Eigen::Matrix3d r = im.in_owner[l].linear();
    const Eigen::Vector3d d = im.in_owner[l] * in.com - b.com;
    b.inertia += r * in.inertia * r.transpose() +
                 in.mass * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
  }
  im.body_com.assign(links.size(), Eigen::Vector3d::Zero());
  for (std::size_t l = 0; l < links.size(); ++l) {
    if (im.owner[l] != static_cast<int>(l)) continue;
    if (bodies[l].links <= 1) {
      // A body of one link: its own numbers, exactly.
      bodies[l].mass = links[l].inertial.mass;
      bodies[l].com = links[l].inertial.com;
      bodies[l].inertia = links[l].inertial.inertia;
    }
    im.body_com[l] = bodies[l].com;
  }
  auto diag_inertia = [](const Eigen::Matrix3d& inertia) {
    // Box links are built with principal axes along the link axes; off-diagonal terms are dropped
    // (a merged hand or pad adds products of inertia of about 1 % of its parent's).
    return btVector3(inertia(0, 0), inertia(1, 1), inertia(2, 2));
  };
  im.body = std::make_unique<btMultiBody>(static_cast<int>(order.size()), bodies[0].mass,
                                          diag_inertia(bodies[0].inertia), false, false);
  im.body->setHasSelfCollision(true);  // which pairs: SelfCollisionFilter
  im.body->setUseGyroTerm(true);
  im.body->setLinearDamping(0.0);
  im.body->setAngularDamping(0.0);
  im.body->setMaxCoordinateVelocity(100.0);

  for (std::size_t i = 0; i < order.size(); ++i) {
    const int c = order[i];
    const auto& joint = joints[links[c].parent_joint];
    const int parent = im.owner[joint.parent_link];
    const int parent_bullet = im.bullet_link[parent];
    // Bullet's link frame is at the body's COM, axes as the URDF link frame.
    const Eigen::Isometry3d joint_in_parent = im.in_owner[joint.parent_link] * joint.origin;
    const Eigen::Quaterniond rot_parent_to_this(joint_in_parent.rotation().transpose());
    const Eigen::Vector3d parent_com_to_pivot = joint_in_parent.translation() - im.body_com[parent];
    const Eigen::Vector3d pivot_to_com = im.body_com[c];
    const double mass = bodies[c].mass;
    const btVector3 inertia = diag_inertia(bodies[c].inertia);
    const int bi = static_cast<int>(i);
    // Bullet's own filter keeps a link from touching its parent; SelfCollisionFilter decides
    // (neighbours never), but a body carrying merged links may touch its parent's through them (a
    // thigh's pad the calf's), which child_shapes_may_touch then sorts out.
    const bool no_parent_contact = !options_.merge_fixed_links;
    switch (joint.type) {
      case robot::JointType::kRevolute:
      case robot::JointType::kContinuous:
        im.body->setupRevolute(bi, mass, inertia, parent_bullet, to_bt(rot_parent_to_this),
                               to_bt(joint.axis.normalized()), to_bt(parent_com_to_pivot),
                               to_bt(pivot_to_com), no_parent_contact);
        break;
      case robot::JointType::kPrismatic:
        im.body->setupPrismatic(bi, mass, inertia, parent_bullet, to_bt(rot_parent_to_this),
                                to_bt(joint.axis.normalized()), to_bt(parent_com_to_pivot),
                                to_bt(pivot_to_com), no_parent_contact);
        break;
      case robot::JointType::kFixed:
        im.body->setupFixed(bi, mass, inertia, parent_bullet, to_bt(rot_parent_to_this),
                            to_bt(parent_com_to_pivot), to_bt(pivot_to_com), no_parent_contact);
        break;
    }
  }
  im.body->finalizeMultiDof();
  im.world->addMultiBody(im.body.get());

  // The one friction direction of each pad (friction_directions = 1): its patch's u or v axis, in
  // a checkerboard over the sole (by the pads' rows along u and columns along v on their body).
  std::map<int, Eigen::Vector3d> pad_axis;  // sensor id -> axis, its link's frame
  {
    std::map<int, std::vector<int>> pads_by_body;
    for (int id : support_pads_)
      pads_by_body[im.owner[description_.sensors()[id].link]].push_back(id);
    for (const auto& [body, ids] : pads_by_body) {
      const auto& first = description_.sensors()[ids.front()];
      const Eigen::Vector3d u = im.in_owner[first.link].linear() * first.u_axis;
      const Eigen::Vector3d v = im.in_owner[first.link].linear() * first.normal.cross(first.u_axis);
      auto rank = [&](const Eigen::Vector3d& axis, int id) {
        // Distinct positions along the axis (to a millimetre) below this pad's.
        const auto& s = description_.sensors()[id];
        const double x = axis.dot(im.in_owner[s.link] * s.centre);
        std::vector<long> seen;
        for (int other : ids) {
          const auto& o = description_.sensors()[other];
          const long k = std::lround(1000.0 * axis.dot(im.in_owner[o.link] * o.centre));
          if (k < std::lround(1000.0 * x) && std::ranges::find(seen, k) == seen.end()) {
            seen.push_back(k);
          }
        }
        return static_cast<int>(seen.size());
      };
      for (int id : ids) {
        const auto& s = description_.sensors()[id];
        const bool along_u = (rank(u, id) + rank(v, id)) % 2 == 0;
        pad_axis[id] = along_u ? s.u_axis : Eigen::Vector3d(s.normal.cross(s.u_axis));
      }
    }
  }

  // Colliders: each body's boxes (its links') in its COM frame, and the pads.
  im.allowed_links.assign(links.size(), std::vector<char>(links.size(), 0));
  for (std::size_t bi = 0; bi <= order.size(); ++bi) {
    const int owner = im.desc_link[bi];
    auto compound = std::make_unique<btCompoundShape>();
    bool has_pads = false;
    const Eigen::Translation3d from_owner(-im.body_com[owner]);
    for (std::size_t l = 0; l < links.size(); ++l) {
      if (im.owner[l] != owner) continue;
      const auto& link = links[l];
      for (const auto& box : link.collision) {
        auto shape = std::make_unique<btBoxShape>(to_bt(Eigen::Vector3d(box.size * 0.5)));
        const Eigen::Isometry3d in_com = from_owner * im.in_owner[l] * box.origin;
        auto& info = im.shape_infos.emplace_back();
        info.allowed = &im.allowed_links;
        info.link = static_cast<int>(l);
        shape->setUserPointer(&info);
        compound->addChildShape(to_bt(in_com), shape.get());
        im.shapes.push_back(std::move(shape));
      }
      // Support pads: a sphere under each sole sensor, protruding a little below the sole, so the
      // robot stands on its sensors as a real one stands on its load cells. A flat box on a flat
      // floor touches at its four corners only, and how the weight is split between corners (and
      // between the feet) is left to the solver's iteration order: the readings wandered by up to
      // a third of full scale at a fixed posture. On soft pads the split is the statics' one.
      for (int id : support_pads_) {
        const auto& s = description_.sensors()[id];
        if (s.link != static_cast<int>(l)) continue;
        const double r = std::min({kPadRadius, 0.5 * s.size.x(), 0.5 * s.size.y()});
        auto sphere = std::make_unique<btSphereShape>(r);
        const Eigen::Vector3d centre = s.centre + s.normal * (kPadProtrusion - r);
        auto& info = im.shape_infos.emplace_back();
        info.allowed = &im.allowed_links;
        info.link = static_cast<int>(l);
        info.pad = id;
        info.friction_axis = to_bt(Eigen::Vector3d(im.in_owner[l].linear() * pad_axis[id]));
        sphere->setUserPointer(&info);
        compound->addChildShape(
            btTransform(btQuaternion::getIdentity(),
                        to_bt(Eigen::Vector3d(from_owner * im.in_owner[l] * centre))),
            sphere.get());
        im.shapes.push_back(std::move(sphere));
        has_pads = true;
      }
    }
    if (compound->getNumChildShapes() == 0) continue;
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
  // Which child shapes of two bodies may touch: a global of Bullet's, answered from each shape's
  // info (the same for every world).
  gCompoundCompoundChildShapePairCallback = &child_shapes_may_touch;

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
  im.servo_inertia.assign(m, 0.0);
  modes_.assign(m, JointMode::kPosition);
  // The links that carry a sole pad: a servo on their path from the root is a leg's.
  std::vector<char> carries_pad(links.size(), 0);
  for (int id : support_pads_) {
    for (int l = description_.sensors()[id].link; l > 0;
         l = joints[links[l].parent_joint].parent_link) {
      carries_pad[l] = 1;
    }
  }
  for (std::size_t k = 0; k < m; ++k) {
    const auto& joint = description_.motor_joint(k);
    const int bl = im.bullet_link[joint.child_link];
    if (bl < 0) return make_error("motor joint '" + joint.name + "' moves a link without mass");
    im.motor_bullet_link[k] = bl;
    const bool explicit_torque =
        options_.servo_model == WorldOptions::ServoModel::kTorque ||
        (options_.servo_model == WorldOptions::ServoModel::kTorqueOffLegs &&
         carries_pad[joint.child_link] == 0);
    if (!explicit_torque) {
      auto motor = std::make_unique<JointMotor>(im.body.get(), bl, joint.max_effort * options_.step,
                                                options_.two_body_joint_rows);
      motor->finalizeMultiDof();  // its rows' storage, which reset() clears before any step
      im.motors[k] = motor.get();
      im.world->addMultiBodyConstraint(motor.get());
      im.constraints.push_back(std::move(motor));
    }
    if (joint.type != robot::JointType::kContinuous) {
      // An explicit servo's joint needs its limit's row before it reaches it (nothing else holds
      // it within the step); a motor row's joint is held by the motor, and keeps Bullet's rows.
      auto limit = std::make_unique<JointLimit>(im.body.get(), bl, joint.lower, joint.upper,
                                                explicit_torque, options_.two_body_joint_rows);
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
  const auto& links = description_.links();
  for (auto [a, b] : self_pairs_) {
    if (links[a].collision.empty() || links[b].collision.empty()) continue;
    im.allowed_links[a][b] = im.allowed_links[b][a] = 1;
    const int ba = im.bullet_link[im.owner[a]], bb = im.bullet_link[im.owner[b]];
    if (ba == bb) continue;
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
  const Eigen::Isometry3d com_pose = root_pose * Eigen::Translation3d(im.body_com[0]);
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
  // Explicit servos take their gain from the joints' inertia in this posture: Bullet's tree
  // factorisation for it (no time passes, nothing moves), then the inertias.
  im.body->computeAccelerationsArticulatedBodyAlgorithmMultiDof(
      0.0, im.scratch_r, im.scratch_v, im.scratch_mat, false, false, false);
  update_servo_inertia();
  // Forget contacts from before the reset.
  for (auto& c : im.colliders) {
    if (c->getBroadphaseHandle() != nullptr) {
      im.world->getBroadphase()->getOverlappingPairCache()->cleanProxyFromPairs(
          c->getBroadphaseHandle(), &im.dispatcher);
    }
  }
  im.touches.clear();
  if (held_) hold(true);  // on the pose reset to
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

namespace {
// A finger presses in and lifts off over this time, it does not strike like a hammer (with
// 10 ms the step's overshoot toppled the robot at 2 N on the forehead, below the static limit of
// about 2.9 N that its feet allow there).
constexpr double kTouchRamp = 0.05;  // s
// Two touches this close on one link are the same finger's place.
constexpr double kSamePlace = 1e-3;  // m
}  // namespace

bool World::add_touch(const Touch& touch) {
  if (!check_touch(touch).empty()) return false;
  Touch t = touch;
  t.normal.normalize();
  auto& touches = impl_->touches;
  auto same = std::ranges::find_if(touches, [&](const Impl::ActiveTouch& a) {
    return a.touch.link == t.link && (a.touch.point - t.point).norm() < kSamePlace;
  });
  if (same != touches.end()) {
    // The finger still pressing there: renewed (its force, `duration` from now), not a second
    // finger on top of it, so that a press held by repeated stimuli stays one press.
    same->touch.force = t.force;
    same->touch.normal = t.normal;
    same->touch.duration = same->elapsed + t.duration;
    return true;
  }
  touches.push_back({t, 0.0});
  return true;
}

bool World::lift_touch(int link, const Eigen::Vector3d& point) {
  for (auto& a : impl_->touches) {
    if (a.touch.link != link || !((a.touch.point - point).norm() < kSamePlace)) continue;
    a.touch.duration = std::min(a.touch.duration, a.elapsed + kTouchRamp);
    return true;
  }
  return false;
}

bool World::touch_sensor(int id, double force, double duration) {
  if (id < 0 || id >= static_cast<int>(description_.sensor_count())) return false;
  const auto& s = description_.sensors()[id];
  return add_touch(Touch{s.link, s.centre, s.normal, force, duration});
}

// The free inertia each explicit servo drives: 1 / (M^-1)_kk of the joint, from Bullet's last
// factorisation of the tree (the response of the joint's own acceleration to a unit torque on it,
// everything else free).
void World::update_servo_inertia() {
  auto& im = *impl_;
  const auto n = static_cast<std::size_t>(im.body->getNumDofs()) + 6;
  im.unit_force.assign(n, 0.0);
  im.unit_response.assign(n, 0.0);
  for (std::size_t k = 0; k < im.motors.size(); ++k) {
    if (im.motors[k] != nullptr) continue;
    const auto dof =
        static_cast<std::size_t>(6 + im.body->getLink(im.motor_bullet_link[k]).m_dofOffset);
    im.unit_force[dof] = 1.0;
    im.body->calcAccelerationDeltasMultiDof(im.unit_force.data(), im.unit_response.data(),
                                            im.scratch_r, im.scratch_v);
    im.unit_force[dof] = 0.0;
    const double response = im.unit_response[dof];
    im.servo_inertia[k] = response > 0.0 ? 1.0 / response : 0.0;
  }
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
    if (motor == nullptr) {
      apply_torque_servo(k, q, v);
      continue;
    }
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

// An explicit servo (WorldOptions::servo_model): the same velocity loop as the motor row's, its
// output a joint torque, gain * (the loop's speed - the joint's) with the gain set from the joint's
// free inertia (torque_servo_gain of the error closed per step), clamped to the joint's effort.
// Compliant and torque off: the same loop holds the joint where it is left against up to the
// friction's torque (stiction: a joint held below it does not creep) and slips beyond it.
void World::apply_torque_servo(std::size_t k, double q, double v) {
  auto& im = *impl_;
  const double dt = options_.step;
  const auto& joint = description_.motor_joint(k);
  const int bl = im.motor_bullet_link[k];
  const double gain = options_.torque_servo_gain * im.servo_inertia[k] / dt;  // N m s / rad
  const double speed_limit = joint.max_velocity > 0.0 ? joint.max_velocity : im.max_velocity[k];
  double torque = 0.0;
  if (modes_[k] == JointMode::kPosition) {
    const double step = std::clamp(im.target[k] - im.setpoint[k], -im.max_velocity[k] * dt,
                                   im.max_velocity[k] * dt);
    im.setpoint[k] += step;
    const double speed = std::clamp(step / dt + options_.servo_gain * (im.setpoint[k] - q) / dt,
                                    -speed_limit, speed_limit);
    torque = std::clamp(gain * (speed - v), -joint.max_effort, joint.max_effort);
  } else {
    const double friction = modes_[k] == JointMode::kCompliant
                                ? options_.compliant_torque + joint.friction
                                : joint.friction;
    const double speed =
        std::clamp(options_.servo_gain * (im.setpoint[k] - q) / dt, -speed_limit, speed_limit);
    torque = gain * (speed - v);
    if (std::abs(torque) > friction) {
      torque = std::copysign(friction, torque);
      im.setpoint[k] = q;  // slipping: it holds where it stops
    }
    im.target[k] = im.setpoint[k];
  }
  im.body->addJointTorque(bl, torque);
  im.effort[k] = torque;
}

World::Clearance World::body_clearance() const {
  Clearance out;
  for (std::size_t l = 0; l < description_.links().size(); ++l) {
    const auto& boxes = description_.links()[l].collision;
    if (foot_links_[l] || boxes.empty()) continue;
    const Eigen::Isometry3d pose = link_pose(static_cast<int>(l));
    for (const robot::Box& box : boxes) {
      const Eigen::Isometry3d frame = pose * box.origin;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d c(corner & 1 ? 0.5 : -0.5, corner & 2 ? 0.5 : -0.5,
                                corner & 4 ? 0.5 : -0.5);
        const double z = (frame * c.cwiseProduct(box.size)).z();
        if (z < out.height) out = {static_cast<int>(l), z};
      }
    }
  }
  return out;
}

Eigen::Isometry3d World::link_pose(int link) const {
  const auto& im = *impl_;
  const int owner = im.owner[link];
  const int bl = im.bullet_link[owner];
  btTransform com =
      (bl < 0) ? im.body->getBaseWorldTransform() : im.body->getLink(bl).m_cachedWorldTransform;
  const Eigen::Isometry3d owner_pose = to_eigen(com) * Eigen::Translation3d(-im.body_com[owner]);
  return owner == link ? owner_pose : owner_pose * im.in_owner[link];
}

void World::apply_touches() {
  auto& im = *impl_;
  const double dt = options_.step;
  for (auto& at : im.touches) {
    const Touch& t = at.touch;
    // A ramp at both ends (kTouchRamp).
    constexpr double kRamp = kTouchRamp;
    const double ramp = std::min(
        {1.0, (at.elapsed + dt) / kRamp, std::max(0.0, (t.duration - at.elapsed) / kRamp)});
    const double f = t.force * ramp;
    const Eigen::Isometry3d pose = link_pose(t.link);
    const Eigen::Vector3d point_w = pose * t.point;
    const Eigen::Vector3d force_w = -(pose.linear() * t.normal) * f;  // pressing inward
    // Forces act at the COM in Bullet: add the moment of the off-centre push.
    const int owner = im.owner[t.link];
    const int owner_bl = im.bullet_link[owner];
    const Eigen::Vector3d com_w = link_pose(owner) * im.body_com[owner];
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

void World::hold(bool on) {
  auto& im = *impl_;
  held_ = on;
  if (!on) return;
  im.hold_pose = im.hold_previous = to_eigen(im.body->getBaseWorldTransform());
}

void World::apply_hold() {
  auto& im = *impl_;
  const Eigen::Isometry3d now = to_eigen(im.body->getBaseWorldTransform());
  const double dt = options_.step;
  const Eigen::Vector3d velocity = (now.translation() - im.hold_previous.translation()) / dt;
  const Eigen::AngleAxisd turned(now.linear() * im.hold_previous.linear().transpose());
  const Eigen::Vector3d omega = turned.axis() * (turned.angle() / dt);
  const Eigen::AngleAxisd back(im.hold_pose.linear() * now.linear().transpose());
  const Eigen::Vector3d force =
      kHoldStiffness * (im.hold_pose.translation() - now.translation()) - kHoldDamping * velocity;
  const Eigen::Vector3d torque =
      kHoldAngularStiffness * back.angle() * back.axis() - kHoldAngularDamping * omega;
  im.body->addBaseForce(to_bt(force));
  im.body->addBaseTorque(to_bt(torque));
  im.hold_previous = now;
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
      const int body_link = im.desc_link[collider->m_link + 1];
      int inv_link = -1;
      Eigen::Isometry3d inv = Eigen::Isometry3d::Identity();
      for (int p = 0; p < mf->getNumContacts(); ++p) {
        const btManifoldPoint& pt = mf->getContactPoint(p);
        const double force = pt.getAppliedImpulse() / dt;
        if (force <= 0.0) continue;
        // The link the contact's child shape belongs to (a body may carry merged links).
        const ShapeInfo* shape = shape_info(collider, on_a ? pt.m_index0 : pt.m_index1);
        const int link = shape != nullptr ? shape->link : body_link;
        if (im.patches_by_link[link].empty()) continue;
        if (link != inv_link) {
          inv = link_pose(link).inverse();
          inv_link = link;
        }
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
  const std::size_t ring =
      static_cast<std::size_t>(std::max(1L, std::lround(options_.imu_window / dt))) + 1;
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
    im.limits[k]->set_margin(margin);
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
  if (held_) apply_hold();
  im.world->stepSimulation(options_.step, 0, options_.step);
  time_ += options_.step;
  ++steps_;
  bool explicit_servos = false;
  for (std::size_t k = 0; k < im.motors.size(); ++k) {
    if (im.motors[k] == nullptr) {
      explicit_servos = true;  // its effort is the torque apply_servos() gave it
    } else {
      im.effort[k] = im.motors[k]->getAppliedImpulse(0) / options_.step;
    }
  }
  if (explicit_servos && steps_ % kServoInertiaEvery == 0) update_servo_inertia();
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
  for (int bl = -1; bl < im.body->getNumLinks(); ++bl) {
    const double m = bl < 0 ? im.body->getBaseMass() : im.body->getLinkMass(bl);
    if (m <= 0.0) continue;
    const btVector3 v =
        im.body->localDirToWorld(bl, im.link_velocity[static_cast<std::size_t>(bl + 1)]);
    sum += m * Eigen::Vector3d(v.x(), v.y(), v.z());
    mass += m;
  }
  return mass > 0.0 ? Eigen::Vector3d(sum / mass) : Eigen::Vector3d::Zero();
}

}  // namespace tbt::sim
