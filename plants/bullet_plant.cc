#include "plants/bullet_plant.h"

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "model/actuation.h"

namespace softmpc {
namespace {

// Caps Bullet puts on velocities and impulses, lifted so they never act.
constexpr double kNoCap = 1e12;

// Arm and obstacles are in separate collision groups, so links collide with obstacles only.
constexpr int kArmGroup = btBroadphaseProxy::DefaultFilter;
constexpr int kObstacleGroup = btBroadphaseProxy::StaticFilter;

btVector3 Bt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }

// An annular plate about z as a compound of convex trapezoids, one per sector of kSectors. The
// inner vertices lie on the hole's circle (the hole is the inscribed polygon, up to 1 − cos(π/K)
// of its radius smaller), the outer ones outside the plate's. Hulls are rounded by their margin
// outwards, so they are shrunk by it first. The children are owned by `owned`.
constexpr int kPlateSectors = 48;
std::unique_ptr<btCompoundShape> PlateWithHoleShape(
    const Obstacle& o, double margin, std::vector<std::unique_ptr<btCollisionShape>>* owned) {
  auto compound = std::make_unique<btCompoundShape>();
  const double pi = 3.14159265358979323846;
  const double r_in = o.hole_radius_m + margin;
  const double r_out = o.radius_m / std::cos(pi / kPlateSectors) - margin;
  const double h = std::max(o.half_height_m - margin, 0.0);
  for (int k = 0; k < kPlateSectors; ++k) {
    auto hull = std::make_unique<btConvexHullShape>();
    for (double a : {2 * pi * k / kPlateSectors, 2 * pi * (k + 1) / kPlateSectors})
      for (double r : {r_in, r_out})
        for (double z : {-h, h})
          hull->addPoint(btVector3(r * std::cos(a), r * std::sin(a), z), false);
    hull->recalcLocalAabb();
    hull->setMargin(margin);
    compound->addChildShape(btTransform::getIdentity(), hull.get());
    owned->push_back(std::move(hull));
  }
  return compound;
}
Eigen::Vector3d Eig(const btVector3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }

// Rotation vector of a unit quaternion (x, y, z, w), exact at 0 and up to π.
Eigen::Vector3d QuatLog(double x, double y, double z, double w) {
  if (w < 0) {
    x = -x;
    y = -y;
    z = -z;
    w = -w;
  }
  const double s = std::sqrt(x * x + y * y + z * z);
  const double scale = s > 1e-12 ? 2.0 * std::atan2(s, w) / s : 2.0 / w;
  return scale * Eigen::Vector3d(x, y, z);
}

Eigen::Quaterniond QuatExp(const Eigen::Vector3d& omega) {
  const double angle = omega.norm();
  if (angle < 1e-300) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, omega / angle));
}

}  // namespace

struct BulletPlant::Impl {
  // Layout of one body of the chain.
  struct Body {
    int parent = -1;  // body index, −1 the base
    bool spherical = false;
    int segment = 0;
    double length = 0, mass = 0, radius = 0;
  };
  struct Joint {  // a bending (spherical) joint
    int link = 0;
    int segment = 0;
    double k_bend = 0, k_twist = 0, d_bend = 0, d_twist = 0;
  };
  std::vector<Body> bodies;
  std::vector<Joint> joints;
  std::vector<int> connector_of_segment;  // body whose far end is the segment end frame

  std::unique_ptr<btDefaultCollisionConfiguration> config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btMultiBodyConstraintSolver> solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::unique_ptr<btMultiBody> mb;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btRigidBody>> obstacles;

  // Implicit damping: (I + h W D) v⁺ = v, W = M⁻¹.
  int ndof = 0;
  Eigen::VectorXd damping;  // D diagonal (ndof)
  Eigen::MatrixXd W, F;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::VectorXd v, v_damped, force_in, accel_out;
  btAlignedObjectArray<btScalar> scratch_r, scratch_r2;
  btAlignedObjectArray<btVector3> scratch_v, scratch_v2;
  btAlignedObjectArray<btMatrix3x3> scratch_m;
  btAlignedObjectArray<btQuaternion> world_to_local;
  btAlignedObjectArray<btVector3> local_origin;

  ~Impl() {
    if (world) {
      for (auto& o : obstacles) world->removeRigidBody(o.get());
      for (auto& c : colliders) world->removeCollisionObject(c.get());
      if (mb) world->removeMultiBody(mb.get());
    }
    for (auto& o : obstacles) delete o->getMotionState();
  }
};

BulletPlant::BulletPlant(const ArmModel& controller_arm, const BulletPlantOptions& options)
    : PlantCore("BulletPlant", kName, controller_arm, options.mismatch, options.valves,
                options.sensor, /*has_truth=*/false),
      options_(options),
      impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("BulletPlantOptions: " + why);
  BuildLayout();
  BuildWorld();
  BuildMultiBody();
  AddColliders();
  AddObstacles();
  SetUpDamping();
  p_mid_ = Eigen::VectorXd::Zero(model_.num_chambers());
  force_u_ = Eigen::VectorXd::Zero(model_.nu());
  Reset(
      RestState(Eigen::VectorXd::Zero(model_.nq()), Eigen::VectorXd::Zero(model_.num_chambers())));
}

// The bodies and bending joints of the discretisation (file comment of bullet_plant.h).
void BulletPlant::BuildLayout() {
  Impl& m = *impl_;
  const ArmParams& arm = model_.params();
  const int n = options_.links_per_segment;
  int previous = -1;
  auto add_body = [&](int parent, bool spherical, int segment, double length, double mass,
                      double radius) {
    m.bodies.push_back({parent, spherical, segment, length, mass, radius});
    return static_cast<int>(m.bodies.size()) - 1;
  };
  for (int s = 0; s < model_.num_segments(); ++s) {
    const SegmentParams& seg = arm.segments[s];
    const double L = seg.length_m, h = L / n;
    auto radius_at = [&](double arc) {
      return 0.5 * (seg.diameter_base_m + (seg.diameter_top_m - seg.diameter_base_m) * arc / L);
    };
    previous = add_body(previous, false, s, h / 2, seg.mass_kg / (2 * n), radius_at(h / 4));
    for (int k = 1; k <= n; ++k) {
      const double len = k < n ? h : h / 2;
      const double mid = (k - 0.5) * h + len / 2;
      previous = add_body(previous, true, s, len, seg.mass_kg * len / L, radius_at(mid));
      Impl::Joint j;
      j.link = previous;
      j.segment = s;
      j.k_bend = n * seg.stiffness_nm_per_rad;
      j.k_twist = options_.twist_stiffness_ratio * j.k_bend;
      j.d_bend = n * seg.damping_nms_per_rad;
      j.d_twist = options_.twist_damping_ratio * j.d_bend;
      m.joints.push_back(j);
    }
    previous = add_body(previous, false, s, seg.connector_length_m, seg.connector_mass_kg,
                        0.5 * seg.diameter_top_m);
    m.connector_of_segment.push_back(previous);
  }
}

void BulletPlant::BuildWorld() {
  Impl& m = *impl_;
  m.config = std::make_unique<btDefaultCollisionConfiguration>();
  m.dispatcher = std::make_unique<btCollisionDispatcher>(m.config.get());
  m.broadphase = std::make_unique<btDbvtBroadphase>();
  m.solver = std::make_unique<btMultiBodyConstraintSolver>();
  m.world = std::make_unique<btMultiBodyDynamicsWorld>(m.dispatcher.get(), m.broadphase.get(),
                                                       m.solver.get(), m.config.get());
  m.world->setGravity(btVector3(0, 0, -model_.params().gravity_mps2));
  m.world->getSolverInfo().m_numIterations = options_.solver_iterations;
}

// The chain of the layout as a fixed-base multibody, with Bullet's own damping, caps and
// sleeping out of the way.
void BulletPlant::BuildMultiBody() {
  Impl& m = *impl_;
  const int nb = static_cast<int>(m.bodies.size());
  // The base is fixed; its mass and inertia do not enter the dynamics.
  m.mb = std::make_unique<btMultiBody>(nb, 1.0, btVector3(1, 1, 1), true, false);
  m.mb->setBaseWorldTransform(btTransform::getIdentity());
  for (int i = 0; i < nb; ++i) {
    const Impl::Body& b = m.bodies[i];
    const double parent_len = b.parent >= 0 ? m.bodies[b.parent].length : 0.0;
    const btVector3 parent_com_to_pivot(0, 0, -parent_len / 2);
    const btVector3 pivot_to_com(0, 0, -b.length / 2);
    const double ixx = b.mass * (3 * b.radius * b.radius + b.length * b.length) / 12;
    const double izz = b.mass * b.radius * b.radius / 2;
    const btVector3 inertia(ixx, ixx, izz);
    if (b.spherical) {
      m.mb->setupSpherical(i, b.mass, inertia, b.parent, btQuaternion::getIdentity(),
                           parent_com_to_pivot, pivot_to_com, true);
    } else {
      m.mb->setupFixed(i, b.mass, inertia, b.parent, btQuaternion::getIdentity(),
                       parent_com_to_pivot, pivot_to_com, true);
    }
  }
  m.mb->finalizeMultiDof();
  m.mb->setLinearDamping(0);
  m.mb->setAngularDamping(0);
  m.mb->setMaxCoordinateVelocity(kNoCap);
  m.mb->setMaxAppliedImpulse(kNoCap);
  m.mb->setCanSleep(false);
  m.mb->setHasSelfCollision(false);
  m.mb->setUseGyroTerm(true);
  m.world->addMultiBody(m.mb.get());
}

// A capsule of its radius and length on every body of non-zero length.
void BulletPlant::AddColliders() {
  Impl& m = *impl_;
  for (int i = 0; i < static_cast<int>(m.bodies.size()); ++i) {
    const Impl::Body& b = m.bodies[i];
    if (b.length <= 0) continue;
    auto shape = std::make_unique<btCapsuleShapeZ>(b.radius, b.length);
    auto col = std::make_unique<btMultiBodyLinkCollider>(m.mb.get(), i);
    col->setCollisionShape(shape.get());
    col->setActivationState(DISABLE_DEACTIVATION);
    m.world->addCollisionObject(col.get(), kArmGroup, kObstacleGroup);
    m.mb->getLink(i).m_collider = col.get();
    m.shapes.push_back(std::move(shape));
    m.colliders.push_back(std::move(col));
  }
}

void BulletPlant::AddObstacles() {
  Impl& m = *impl_;
  for (size_t k = 0; k < options_.obstacles.size(); ++k) {
    const Obstacle& o = options_.obstacles[k];
    std::unique_ptr<btCollisionShape> shape;
    switch (o.shape) {
      case Obstacle::Shape::kSphere:
        shape = std::make_unique<btSphereShape>(o.radius_m);
        break;
      case Obstacle::Shape::kBox:
        shape = std::make_unique<btBoxShape>(Bt(o.half_extents_m));
        shape->setMargin(options_.obstacle_margin_m);
        break;
      case Obstacle::Shape::kCylinder:
        shape =
            std::make_unique<btCylinderShapeZ>(btVector3(o.radius_m, o.radius_m, o.half_height_m));
        shape->setMargin(options_.obstacle_margin_m);
        break;
      case Obstacle::Shape::kPlateWithHole:
        shape = PlateWithHoleShape(o, options_.obstacle_margin_m, &m.shapes);
        break;
    }
    btTransform tr = btTransform::getIdentity();
    tr.setOrigin(Bt(o.center));
    auto* motion = new btDefaultMotionState(tr);
    btRigidBody::btRigidBodyConstructionInfo info(0.0, motion, shape.get());
    auto body = std::make_unique<btRigidBody>(info);
    body->setUserIndex(static_cast<int>(k));
    m.world->addRigidBody(body.get(), kObstacleGroup, kArmGroup);
    m.shapes.push_back(std::move(shape));
    m.obstacles.push_back(std::move(body));
  }
}

// The joint dampers' diagonal and the buffers of their implicit step (UpdateDampingFactor).
void BulletPlant::SetUpDamping() {
  Impl& m = *impl_;
  m.ndof = m.mb->getNumDofs();
  m.damping = Eigen::VectorXd::Zero(m.ndof);
  for (const Impl::Joint& j : m.joints) {
    const int off = m.mb->getLink(j.link).m_dofOffset;
    m.damping[off] = j.d_bend;
    m.damping[off + 1] = j.d_bend;
    m.damping[off + 2] = j.d_twist;
  }
  m.W = Eigen::MatrixXd::Zero(m.ndof, m.ndof);
  m.F = m.W;
  m.lu = Eigen::PartialPivLU<Eigen::MatrixXd>(m.ndof);
  m.v = Eigen::VectorXd::Zero(m.ndof);
  m.v_damped = m.v;
  m.force_in = Eigen::VectorXd::Zero(6 + m.ndof);
  m.accel_out = Eigen::VectorXd::Zero(6 + m.ndof);
  m.world_to_local.resize(m.bodies.size() + 1);
  m.local_origin.resize(m.bodies.size() + 1);
}

BulletPlant::~BulletPlant() = default;

int BulletPlant::num_links() const { return static_cast<int>(impl_->bodies.size()); }

double BulletPlant::total_mass() const {
  double sum = 0;
  for (const auto& b : impl_->bodies) sum += b.mass;
  return sum;
}

double BulletPlant::link_radius(int link) const { return impl_->bodies.at(link).radius; }
double BulletPlant::link_length(int link) const { return impl_->bodies.at(link).length; }

std::vector<Eigen::Vector3d> BulletPlant::JointRotations(int segment) const {
  std::vector<Eigen::Vector3d> out;
  for (const Impl::Joint& j : impl_->joints) {
    if (j.segment != segment) continue;
    const btScalar* q = impl_->mb->getJointPosMultiDof(j.link);
    out.push_back(QuatLog(q[0], q[1], q[2], q[3]));
  }
  return out;
}

namespace {
Eigen::Isometry3d ToIsometry(const btQuaternion& world_to_local, const btVector3& origin) {
  const btQuaternion r = world_to_local.inverse();
  Eigen::Isometry3d f = Eigen::Isometry3d::Identity();
  f.linear() = Eigen::Quaterniond(r.w(), r.x(), r.y(), r.z()).toRotationMatrix();
  f.translation() = Eig(origin);
  return f;
}
}  // namespace

std::vector<Eigen::Isometry3d> BulletPlant::LinkFrames() const {
  Impl& m = *impl_;
  m.mb->forwardKinematics(m.world_to_local, m.local_origin);
  std::vector<Eigen::Isometry3d> frames(m.bodies.size());
  for (size_t i = 0; i < m.bodies.size(); ++i)
    frames[i] = ToIsometry(m.world_to_local[i + 1], m.local_origin[i + 1]);
  return frames;
}

void BulletPlant::SegmentEndFrames(std::vector<Eigen::Isometry3d>* frames) const {
  Impl& m = *impl_;
  m.mb->forwardKinematics(m.world_to_local, m.local_origin);
  (*frames)[0] = Eigen::Isometry3d::Identity();
  for (int s = 0; s < model_.num_segments(); ++s) {
    const int c = m.connector_of_segment[s];
    Eigen::Isometry3d f = ToIsometry(m.world_to_local[c + 1], m.local_origin[c + 1]);
    f.translation() += f.linear() * Eigen::Vector3d(0, 0, -m.bodies[c].length / 2);
    (*frames)[s + 1] = f;
  }
}

void BulletPlant::ApplyJointTorques(const Eigen::VectorXd& pressure) {
  Impl& m = *impl_;
  ChamberToPseudo(model_, pressure, force_u_);
  const ArmParams& arm = model_.params();
  for (const Impl::Joint& j : m.joints) {
    const btScalar* q = m.mb->getJointPosMultiDof(j.link);
    const Eigen::Vector3d w = QuatLog(q[0], q[1], q[2], q[3]);
    const double a = arm.segments[j.segment].actuation_gain_nm_per_pa;
    const double fx = a * force_u_[2 * j.segment], fy = a * force_u_[2 * j.segment + 1];
    m.mb->addJointTorqueMultiDof(j.link, 0, -j.k_bend * w.x() + fy);
    m.mb->addJointTorqueMultiDof(j.link, 1, -j.k_bend * w.y() - fx);
    m.mb->addJointTorqueMultiDof(j.link, 2, -j.k_twist * w.z());
  }
  if (!tip_force_.isZero(0.0)) {
    // Force at the tip point = the same force at the body's centre of mass plus its moment.
    const int c = m.connector_of_segment.back();
    const btVector3 com = m.mb->localPosToWorld(c, btVector3(0, 0, 0));
    const btVector3 tip = m.mb->localPosToWorld(c, btVector3(0, 0, -m.bodies[c].length / 2));
    const btVector3 f = Bt(tip_force_);
    m.mb->addLinkForce(c, f);
    m.mb->addLinkTorque(c, (tip - com).cross(f));
  }
}

void BulletPlant::UpdateDampingFactor(double h) {
  Impl& m = *impl_;
  // Refresh Bullet's articulated-body caches at the current configuration (dt = 0: no velocity
  // change), then M⁻¹ column by column.
  m.mb->computeAccelerationsArticulatedBodyAlgorithmMultiDof(0, m.scratch_r, m.scratch_v,
                                                             m.scratch_m, false, false, false);
  for (int c = 0; c < m.ndof; ++c) {
    m.force_in.setZero();
    m.force_in[6 + c] = 1;
    m.mb->calcAccelerationDeltasMultiDof(m.force_in.data(), m.accel_out.data(), m.scratch_r2,
                                         m.scratch_v2);
    m.W.col(c) = m.accel_out.tail(m.ndof);
  }
  m.F = m.W * (h * m.damping).asDiagonal();
  m.F.diagonal().array() += 1.0;
  m.lu.compute(m.F);
}

void BulletPlant::ApplyDamping() {
  Impl& m = *impl_;
  const btScalar* vel = m.mb->getVelocityVector();
  for (int i = 0; i < m.ndof; ++i) m.v[i] = vel[6 + i];
  m.v_damped = m.lu.solve(m.v);
  for (const Impl::Joint& j : m.joints) {
    const int off = m.mb->getLink(j.link).m_dofOffset;
    const double w[3] = {m.v_damped[off], m.v_damped[off + 1], m.v_damped[off + 2]};
    m.mb->setJointVelMultiDof(j.link, w);
  }
}

void BulletPlant::CollectContacts() {
  Impl& m = *impl_;
  btDispatcher* d = m.world->getDispatcher();
  for (int i = 0; i < d->getNumManifolds(); ++i) {
    btPersistentManifold* man = d->getManifoldByIndexInternal(i);
    const btCollisionObject* a = man->getBody0();
    const btCollisionObject* b = man->getBody1();
    const btMultiBodyLinkCollider* link = btMultiBodyLinkCollider::upcast(a);
    const btCollisionObject* other = b;
    bool link_is_a = true;
    if (!link) {
      link = btMultiBodyLinkCollider::upcast(b);
      other = a;
      link_is_a = false;
    }
    if (!link || btMultiBodyLinkCollider::upcast(other)) continue;
    for (int p = 0; p < man->getNumContacts(); ++p) {
      const btManifoldPoint& pt = man->getContactPoint(p);
      if (pt.getDistance() > 0) continue;
      const double depth = -pt.getDistance();
      const Eigen::Vector3d where =
          Eig(link_is_a ? pt.getPositionWorldOnA() : pt.getPositionWorldOnB());
      auto it = std::find_if(contacts_.begin(), contacts_.end(), [&](const Contact& c) {
        return c.link == link->m_link && c.obstacle == other->getUserIndex();
      });
      if (it == contacts_.end()) {
        contacts_.push_back({link->m_link, other->getUserIndex(), depth, where});
      } else if (depth > it->depth_m) {
        it->depth_m = depth;
        it->point = where;
      }
    }
  }
}

StepStatus BulletPlant::Advance(double dt) {
  actuator_.Command(time_, command_);
  Impl& m = *impl_;
  const int substeps = std::max(1, static_cast<int>(std::ceil(dt / options_.substep_s - 1e-9)));
  const double h = dt / substeps;
  const double t0 = time_;
  contacts_.clear();
  for (int i = 0; i < substeps; ++i) {
    const double a = t0 + i * h, b = (i + 1 == substeps) ? t0 + dt : t0 + (i + 1) * h;
    if (i % options_.damping_update_substeps == 0) UpdateDampingFactor(h);
    const double mid = 0.5 * (a + b);
    actuator_.Advance(a, mid);
    p_mid_ = actuator_.pressure();
    actuator_.Advance(mid, b);
    m.mb->clearForcesAndTorques();
    ApplyJointTorques(p_mid_);
    m.world->stepSimulation(h, 0, h);
    ApplyDamping();
    CollectContacts();
    time_ = b;
  }
  const btScalar* vel = m.mb->getVelocityVector();
  for (int i = 0; i < m.ndof; ++i) {
    if (!std::isfinite(vel[6 + i])) return StepStatus::kIntegratorFailure;
  }
  return StepStatus::kOk;
}

void BulletPlant::MeasureTruth(Measurement* truth) {
  SegmentEndFrames(&truth->frames);
  truth->chamber_pressures = actuator_.pressure();
}

std::vector<double> BulletPlant::OwnRestState(
    const Eigen::Ref<const Eigen::VectorXd>& q,
    const Eigen::Ref<const Eigen::VectorXd>& /*p*/) const {
  const int n = options_.links_per_segment;
  std::vector<double> v;
  for (const Impl::Joint& j : impl_->joints) {
    const SegmentParams& seg = model_.params().segments[j.segment];
    const int k = static_cast<int>(&j - impl_->joints.data()) % n;  // 0-based joint in segment
    const double arc = (k + 0.5) * seg.length_m / n;
    const int sections = seg.sections;
    const int local = std::min(static_cast<int>(arc / (seg.length_m / sections)), sections - 1);
    const int sec = model_.first_section(j.segment) + local;
    const double scale = static_cast<double>(sections) / n;  // h / section length
    const Eigen::Vector3d omega(q[2 * sec + 1] * scale, -q[2 * sec] * scale, 0);
    const Eigen::Quaterniond quat = QuatExp(omega);
    v.insert(v.end(), {quat.x(), quat.y(), quat.z(), quat.w()});
  }
  v.insert(v.end(), 3 * impl_->joints.size(), 0.0);  // velocities
  return v;
}

int BulletPlant::OwnStateSize() const { return 7 * static_cast<int>(impl_->joints.size()); }

std::vector<double> BulletPlant::OwnState() const {
  std::vector<double> v;
  for (const Impl::Joint& j : impl_->joints) {
    const btScalar* q = impl_->mb->getJointPosMultiDof(j.link);
    v.insert(v.end(), q, q + 4);
  }
  for (const Impl::Joint& j : impl_->joints) {
    const btScalar* w = impl_->mb->getJointVelMultiDof(j.link);
    v.insert(v.end(), w, w + 3);
  }
  return v;
}

void BulletPlant::RestoreOwnState(const Eigen::VectorXd& own, const Eigen::Vector3d& tip_force) {
  Impl& m = *impl_;
  const int nj = static_cast<int>(m.joints.size());
  if (!own.allFinite() || !tip_force.allFinite())
    throw std::invalid_argument("BulletPlant::Reset: malformed state");
  for (int i = 0; i < nj; ++i) {
    Eigen::Vector4d qv = own.segment<4>(4 * i);
    if (!(qv.norm() > 0)) throw std::invalid_argument("BulletPlant::Reset: zero joint quaternion");
    if (std::abs(qv.norm() - 1) > 1e-9) qv.normalize();  // keep restored states bit-exact
    const double q[4] = {qv[0], qv[1], qv[2], qv[3]};
    const double w[3] = {own[4 * nj + 3 * i], own[4 * nj + 3 * i + 1], own[4 * nj + 3 * i + 2]};
    m.mb->setJointPosMultiDof(m.joints[i].link, q);
    m.mb->setJointVelMultiDof(m.joints[i].link, w);
  }
  m.mb->clearForcesAndTorques();
  m.mb->forwardKinematics(m.world_to_local, m.local_origin);
  m.mb->updateCollisionObjectWorldTransforms(m.world_to_local, m.local_origin);
  for (auto& c : m.colliders) {
    if (c->getBroadphaseHandle()) {
      m.broadphase->getOverlappingPairCache()->cleanProxyFromPairs(c->getBroadphaseHandle(),
                                                                   m.dispatcher.get());
    }
  }
  contacts_.clear();
}

}  // namespace softmpc
