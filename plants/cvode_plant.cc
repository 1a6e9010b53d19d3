#include "plants/cvode_plant.h"

#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "model/actuation.h"
#include "model/dynamics.h"
#include "model/kinematics.h"

namespace softmpc {

struct CvodePlant::Cvode {
  SUNContext ctx = nullptr;
  void* mem = nullptr;
  N_Vector y = nullptr;
  N_Vector abstol = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver ls = nullptr;
  std::string last_error;

  ~Cvode() {
    if (mem) CVodeFree(&mem);
    if (ls) SUNLinSolFree(ls);
    if (A) SUNMatDestroy(A);
    if (abstol) N_VDestroy(abstol);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
};

namespace {

// Integration pieces shorter than this (s) are skipped: they arise when a delayed command
// change falls within rounding of a step boundary, and CVODE cannot start on them.
constexpr double kMinPiece = 1e-12;

int Rhs(realtype /*t*/, N_Vector y, N_Vector ydot, void* user_data) {
  auto* plant = static_cast<CvodePlant*>(user_data);
  const long n = N_VGetLength_Serial(y);
  Eigen::Map<const Eigen::VectorXd> ym(N_VGetArrayPointer(y), n);
  Eigen::Map<Eigen::VectorXd> yd(N_VGetArrayPointer(ydot), n);
  if (!ym.allFinite()) return 1;  // recoverable: CVODE retries with a smaller step
  plant->Derivative(ym, Eigen::VectorXd(), yd);
  return yd.allFinite() ? 0 : 1;
}

// Difference-quotient dense Jacobian, column j = (f(y + h_j e_j) − f(y)) / h_j with
// h_j = √ε·max(|y_j|, s_j), s_j the typical size of the state (1 rad, 1 rad/s, 1 Pa). CVODE's
// built-in one does the same but allocates at every call.
constexpr double kTypicalState = 1.0;

int Jacobian(realtype /*t*/, N_Vector y, N_Vector fy, SUNMatrix J, void* user_data, N_Vector tmp1,
             N_Vector tmp2, N_Vector /*tmp3*/) {
  auto* plant = static_cast<CvodePlant*>(user_data);
  const long n = N_VGetLength_Serial(y);
  Eigen::Map<const Eigen::VectorXd> ym(N_VGetArrayPointer(y), n), f0(N_VGetArrayPointer(fy), n);
  Eigen::Map<Eigen::VectorXd> yp(N_VGetArrayPointer(tmp1), n), fp(N_VGetArrayPointer(tmp2), n);
  const double srur = std::sqrt(std::numeric_limits<double>::epsilon());
  yp = ym;
  for (long j = 0; j < n; ++j) {
    const double h = srur * std::max(std::abs(ym[j]), kTypicalState);
    yp[j] = ym[j] + h;
    plant->Derivative(yp, Eigen::VectorXd(), fp);
    yp[j] = ym[j];
    if (!fp.allFinite()) return 1;
    Eigen::Map<Eigen::VectorXd>(SUNDenseMatrix_Column(J, j), n) = (fp - f0) / h;
  }
  return 0;
}

void ErrHandler(int /*code*/, const char* module, const char* function, char* msg, void* data) {
  auto* cv = static_cast<std::string*>(data);
  *cv = std::string(module) + "::" + function + ": " + msg;
}

void CheckFlag(int flag, const char* what) {
  if (flag < 0) throw std::runtime_error(std::string("CVODE setup failed in ") + what);
}

}  // namespace

CvodePlant::CvodePlant(const ArmModel& controller_arm, const CvodePlantOptions& options)
    : PlantCore("CvodePlant", kName, controller_arm, options.mismatch, options.valves,
                options.sensor, /*has_truth=*/true),
      options_(options),
      data_(model_.MakeData()),
      actuator_backup_(actuator_) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("CvodePlantOptions: " + why);
  const int nq = model_.nq(), nc = model_.num_chambers();
  const int n = 2 * nq + nc;
  y_ = Eigen::VectorXd::Zero(n);
  y_backup_ = y_;
  delayed_ = Eigen::VectorXd::Zero(nc);
  tau_ext_ = Eigen::VectorXd::Zero(nq);
  u_ = Eigen::VectorXd::Zero(model_.nu());
  ddq_ = Eigen::VectorXd::Zero(nq);

  cvode_ = std::make_unique<Cvode>();
  Cvode& cv = *cvode_;
  CheckFlag(SUNContext_Create(nullptr, &cv.ctx), "SUNContext_Create");
  cv.y = N_VNew_Serial(n, cv.ctx);
  cv.abstol = N_VNew_Serial(n, cv.ctx);
  if (!cv.y || !cv.abstol) throw std::runtime_error("CVODE: N_VNew_Serial failed");
  Eigen::Map<Eigen::VectorXd> at(N_VGetArrayPointer(cv.abstol), n);
  at.head(2 * nq).setConstant(options_.atol);
  at.tail(nc).setConstant(options_.atol_pa);
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(cv.y), n) = y_;
  cv.mem = CVodeCreate(CV_BDF, cv.ctx);
  if (!cv.mem) throw std::runtime_error("CVodeCreate failed");
  CheckFlag(CVodeInit(cv.mem, Rhs, 0.0, cv.y), "CVodeInit");
  CheckFlag(CVodeSetUserData(cv.mem, this), "CVodeSetUserData");
  CheckFlag(CVodeSetErrHandlerFn(cv.mem, ErrHandler, &cv.last_error), "CVodeSetErrHandlerFn");
  CheckFlag(CVodeSVtolerances(cv.mem, options_.rtol, cv.abstol), "CVodeSVtolerances");
  cv.A = SUNDenseMatrix(n, n, cv.ctx);
  cv.ls = SUNLinSol_Dense(cv.y, cv.A, cv.ctx);
  if (!cv.A || !cv.ls) throw std::runtime_error("CVODE: dense matrix / solver creation failed");
  CheckFlag(CVodeSetLinearSolver(cv.mem, cv.ls, cv.A), "CVodeSetLinearSolver");
  CheckFlag(CVodeSetJacFn(cv.mem, Jacobian), "CVodeSetJacFn");
  CheckFlag(CVodeSetMaxNumSteps(cv.mem, options_.max_steps), "CVodeSetMaxNumSteps");
  if (options_.max_step_s > 0)
    CheckFlag(CVodeSetMaxStep(cv.mem, options_.max_step_s), "CVodeSetMaxStep");

  Reset(RestState(Eigen::VectorXd::Zero(nq), Eigen::VectorXd::Zero(nc)));
}

CvodePlant::~CvodePlant() = default;

const std::string& CvodePlant::last_error() const { return cvode_->last_error; }

void CvodePlant::SetGeneralisedForce(const Eigen::Ref<const Eigen::VectorXd>& force_nm) {
  if (force_nm.size() == 0) {
    generalised_force_.resize(0);
    return;
  }
  if (force_nm.size() != model_.nq() || !force_nm.allFinite()) {
    throw std::invalid_argument("CvodePlant::SetGeneralisedForce: needs " +
                                std::to_string(model_.nq()) + " finite entries");
  }
  generalised_force_ = force_nm;
}

void CvodePlant::Derivative(const Eigen::Ref<const Eigen::VectorXd>& y,
                            const Eigen::Ref<const Eigen::VectorXd>& delayed,
                            Eigen::Ref<Eigen::VectorXd> ydot) {
  ++rhs_evaluations_;
  const int nq = model_.nq(), nc = model_.num_chambers();
  const auto q = y.head(nq);
  const auto dq = y.segment(nq, nq);
  const auto p = y.tail(nc);
  const double* cmd = delayed.size() == nc ? delayed.data() : delayed_.data();
  Dynamics(model_, data_, q, dq);
  const bool tip = !tip_force_.isZero(0.0);
  const bool force = tip || generalised_force_.size() > 0;
  if (tip) {
    Kinematics(model_, data_, q);
    tau_ext_.noalias() = data_.tip_jacobian.transpose() * tip_force_;
  } else if (force) {
    tau_ext_.setZero();
  }
  if (generalised_force_.size() > 0) tau_ext_ += generalised_force_;
  ChamberToPseudo(model_, p, u_);
  if (force) {
    ForwardDynamics(model_, data_, q, dq, u_, tau_ext_, ddq_);
  } else {
    ForwardDynamics(model_, data_, q, dq, u_, Eigen::VectorXd(), ddq_);
  }
  ydot.head(nq) = dq;
  ydot.segment(nq, nq) = ddq_;
  const auto& tau = actuator_.options().tau_s;
  for (int j = 0; j < nc; ++j) ydot[2 * nq + j] = (cmd[j] - p[j]) / tau[j];
}

bool CvodePlant::Integrate(double t0, double t1) {
  Cvode& cv = *cvode_;
  const int n = static_cast<int>(y_.size());
  Eigen::Map<Eigen::VectorXd> y(N_VGetArrayPointer(cv.y), n);
  y = y_;
  if (CVodeReInit(cv.mem, t0, cv.y) < 0) return false;
  if (CVodeSetStopTime(cv.mem, t1) < 0) return false;
  realtype t = t0;
  const int flag = CVode(cv.mem, t1, cv.y, &t, CV_NORMAL);
  if (flag < 0 || !y.allFinite()) return false;
  y_ = y;
  return true;
}

StepStatus CvodePlant::Advance(double dt) {
  y_backup_ = y_;
  actuator_backup_ = actuator_;
  actuator_.Command(time_, command_);
  const double t_end = time_ + dt;
  double a = time_;
  while (a < t_end) {
    const double b = actuator_.NextChange(a, t_end);
    actuator_.DelayedCommand(a, delayed_);
    if (b - a > kMinPiece && !Integrate(a, b)) {
      y_ = y_backup_;
      actuator_ = actuator_backup_;
      return StepStatus::kIntegratorFailure;
    }
    actuator_.Forget(a);
    a = b;
  }
  actuator_.Forget(t_end);
  actuator_.set_pressure(y_.tail(model_.num_chambers()));
  time_ = t_end;
  return StepStatus::kOk;
}

void CvodePlant::MeasureTruth(Measurement* truth) {
  const int nq = model_.nq();
  Kinematics(model_, data_, y_.head(nq));
  truth->frames[0] = data_.frames[0];
  for (int s = 0; s < model_.num_segments(); ++s)
    truth->frames[s + 1] = data_.frames[data_.frame_of_segment_end[s]];
  truth->chamber_pressures = y_.tail(model_.num_chambers());
  truth->q_true = y_.head(nq);
  truth->dq_true = y_.segment(nq, nq);
}

std::vector<double> CvodePlant::OwnRestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                             const Eigen::Ref<const Eigen::VectorXd>& p) const {
  std::vector<double> v;
  for (int i = 0; i < q.size(); ++i) v.push_back(q[i]);
  for (int i = 0; i < q.size(); ++i) v.push_back(0.0);
  for (int j = 0; j < p.size(); ++j) v.push_back(p[j]);
  return v;
}

std::vector<double> CvodePlant::OwnMovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                               const Eigen::Ref<const Eigen::VectorXd>& dq,
                                               const Eigen::Ref<const Eigen::VectorXd>& p) const {
  std::vector<double> v = OwnRestState(q, p);
  for (int i = 0; i < dq.size(); ++i) v[q.size() + i] = dq[i];
  return v;
}

std::vector<double> CvodePlant::OwnState() const {
  return std::vector<double>(y_.data(), y_.data() + y_.size());
}

void CvodePlant::RestoreOwnState(const Eigen::VectorXd& own, const Eigen::Vector3d& /*tip_force*/) {
  if (!own.allFinite()) throw std::invalid_argument("CvodePlant::Reset: malformed state");
  y_ = own;
}

}  // namespace softmpc
