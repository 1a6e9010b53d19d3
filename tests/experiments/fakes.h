// Small, exactly solvable stand-ins for the plant and the controller, so the runner, suites
// and metrics are tested independently of CVODE, Bullet and Ipopt.
//
// FakePlant: one segment, three chambers (C of docs/design.md), q = (θx, θy) with the exact
// first-order response q̇ = (g·C p − q)/τ; tip = (L θx, L θy, −L). Optional Gaussian tip noise
// drawn from mt19937_64(seed + sample index); a contact is reported while the tip is inside an
// obstacle sphere. It records every Step() (dt and command) for timing tests.
//
// FakeController: commands the chamber pressures that hold the preview point `lookahead`
// steps ahead statically (tip = L g C p), rate-limited to `rate_limit_pa` per step; reports
// `solve_ms` as its solve time; every `fallback_every`-th step is flagged as a fallback;
// `bad_every`-th step returns a NaN command.
//
// Crash injection (suite worker tests only; it kills whatever process runs the plant): plant
// options crash_at_s and crash ("segv", "abort" or "exit") make Step() at t ≥ crash_at_s die by a
// real invalid memory write (SIGSEGV), std::abort() (SIGABRT), or _exit(3) without a word.
#pragma once

#include <sys/mman.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "controllers/controller.h"
#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "model/arm_model.h"
#include "plants/plant.h"

namespace softmpc::testing {

constexpr double kFakeLength = 0.25;  // m
constexpr double kFakeGain = 2e-5;    // rad/Pa
constexpr double kFakePmax = 65000;   // Pa
/// Wall-clock sleep per Compute() (ms), to make runs slow enough to interrupt; no effect on output.
inline int g_fake_sleep_ms = 0;

inline Eigen::Matrix<double, 2, 3> FakeC() {
  Eigen::Matrix<double, 2, 3> C;
  const double s = std::sqrt(3.0) / 2;
  C << 1, -0.5, -0.5, 0, s, -s;
  return C;
}

// Pseudo-pressure u -> chamber pressures (minimum norm, shifted to min 0, clamped).
inline Eigen::Vector3d FakeChambers(const Eigen::Vector2d& u) {
  Eigen::Vector3d p = (2.0 / 3.0) * FakeC().transpose() * u;
  p.array() -= p.minCoeff();
  return p.cwiseMin(kFakePmax).cwiseMax(0.0);
}

struct FakePlantOptions {
  double tau_s = 0.2;
  double noise_m = 0;
  double fail_at_s = -1;  ///< Step() reports an integrator failure from this time on (< 0: never)
  double crash_at_s = -1; ///< Step() kills the process from this time on (< 0: never)
  std::string crash = "segv";  ///< how: segv | abort | exit
  std::uint64_t seed = 0;
  std::vector<ObstacleSpec> obstacles;
};

[[noreturn]] inline void CrashNow(const std::string& how) {
  if (how == "abort") std::abort();
  if (how == "exit") ::_exit(3);
  // A write to a page with no access: a genuine access violation (SIGSEGV) that the compiler
  // cannot remove (a null-pointer write is undefined behaviour and GCC drops it).
  void* page = ::mmap(nullptr, 4096, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  *static_cast<volatile int*>(page) = 1;
  std::abort();
}

class FakePlant final : public Plant {
 public:
  explicit FakePlant(FakePlantOptions o) : o_(std::move(o)) {
    m_.frames.resize(2, Eigen::Isometry3d::Identity());
    p_.setZero();
  }
  void Reset(const PlantState& s) override {
    t_ = s.time_s;
    q_ = s.values.head<2>();
    p_ = s.values.segment<3>(2);
    sample_ = 0;
    steps.clear();
    received.clear();
  }
  PlantState RestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                       const Eigen::Ref<const Eigen::VectorXd>& p) const override {
    PlantState s;
    s.plant = "fake";
    s.values.resize(5);
    s.values << q, p;
    return s;
  }
  StepStatus Step(double dt, const Eigen::Ref<const Eigen::VectorXd>& p) override {
    received.push_back(p);  // as sent, before this plant's own checks
    if (!p.allFinite() || p.size() != 3) return StepStatus::kCommandRejected;
    if (o_.fail_at_s >= 0 && t_ >= o_.fail_at_s) return StepStatus::kIntegratorFailure;
    if (o_.crash_at_s >= 0 && t_ >= o_.crash_at_s) CrashNow(o_.crash);
    p_ = p.cwiseMax(0.0).cwiseMin(kFakePmax);
    steps.push_back({t_, dt, p_});
    const Eigen::Vector2d target = kFakeGain * FakeC() * p_;
    const double a = 1 - std::exp(-dt / o_.tau_s);
    dq_ = (target - q_) / o_.tau_s * std::exp(-dt / o_.tau_s);
    q_ += a * (target - q_);
    t_ += dt;
    contacts_.clear();
    for (std::size_t i = 0; i < o_.obstacles.size(); ++i) {
      if ((Tip() - o_.obstacles[i].center).norm() < o_.obstacles[i].radius_m) {
        Contact c;
        c.link = 0;
        c.obstacle = static_cast<int>(i);
        contacts_.push_back(c);
      }
    }
    return StepStatus::kOk;
  }
  const Measurement& Measure() override {
    m_.time_s = t_;
    Eigen::Vector3d tip = Tip();
    if (o_.noise_m > 0) {
      std::mt19937_64 rng(o_.seed * 1000003ULL + sample_);
      std::normal_distribution<double> n(0, o_.noise_m);
      for (int i = 0; i < 3; ++i) tip[i] += n(rng);
    }
    ++sample_;
    m_.frames[1].translation() = tip;
    m_.chamber_pressures = p_;
    m_.q_true = q_;
    m_.dq_true = dq_;
    return m_;
  }
  PlantState state() const override {
    PlantState s = RestState(q_, p_);
    s.time_s = t_;
    return s;
  }
  double time() const override { return t_; }
  int num_segments() const override { return 1; }
  const std::vector<Contact>& contacts() const override { return contacts_; }
  std::string name() const override { return "fake"; }

  struct StepRecord {
    double t, dt;
    Eigen::Vector3d p;
  };
  std::vector<StepRecord> steps;
  /// Every command Step was given, as given (the runner must never send a non-finite one).
  std::vector<Eigen::VectorXd> received;

 private:
  Eigen::Vector3d Tip() const { return {kFakeLength * q_.x(), kFakeLength * q_.y(), -kFakeLength}; }
  FakePlantOptions o_;
  double t_ = 0;
  Eigen::Vector2d q_ = Eigen::Vector2d::Zero(), dq_ = Eigen::Vector2d::Zero();
  Eigen::Vector3d p_;
  std::uint64_t sample_ = 0;
  Measurement m_;
  std::vector<Contact> contacts_;
};

struct FakeControllerOptions {
  double period_s = 0.1;
  int horizon = 5;
  int lookahead = 0;
  double rate_limit_pa = 1e9;
  double solve_ms = 1;
  int fallback_every = 0;
  int bad_every = 0;
  SolveStatus status = SolveStatus::kSolved;  ///< reported on every step
};

class FakeController final : public Controller {
 public:
  explicit FakeController(FakeControllerOptions o) : o_(o) {
    cmd_.chamber_pressures = Eigen::Vector3d::Zero();
    cmd_.pseudo_pressures = Eigen::Vector2d::Zero();
  }
  void Reset(const Observation& first) override {
    cmd_.chamber_pressures = first.chamber_pressures;
    step_ = 0;
    previews.clear();
    stats_ = {};
  }
  const Command& Compute(const Observation&, const ReferencePreview& ref) override {
    ++step_;
    previews.push_back(ref.points);
    if (g_fake_sleep_ms > 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(g_fake_sleep_ms));
    const Eigen::Vector3d r =
        ref.points[std::min<std::size_t>(o_.lookahead, ref.points.size() - 1)];
    const Eigen::Vector2d u = Eigen::Vector2d(r.x(), r.y()) / (kFakeLength * kFakeGain);
    const Eigen::Vector3d target = FakeChambers(u);
    const Eigen::Vector3d prev = cmd_.chamber_pressures;
    cmd_.chamber_pressures =
        prev + (target - prev).cwiseMax(-o_.rate_limit_pa).cwiseMin(o_.rate_limit_pa);
    cmd_.pseudo_pressures = FakeC() * cmd_.chamber_pressures;
    stats_.status = o_.status;
    stats_.solve_time_s = o_.solve_ms * 1e-3;
    stats_.fallback = o_.fallback_every > 0 && step_ % o_.fallback_every == 0;
    if (stats_.fallback) ++stats_.fallback_count;
    if (o_.bad_every > 0 && step_ % o_.bad_every == 0) {
      bad_ = cmd_;
      bad_.chamber_pressures[0] = NAN;
      return bad_;
    }
    return cmd_;
  }
  const ControllerStats& stats() const override { return stats_; }
  double period() const override { return o_.period_s; }
  int horizon() const override { return o_.horizon; }
  std::string name() const override { return "fake_tracker"; }
  /// The reference preview of every Compute, as given.
  std::vector<std::vector<Eigen::Vector3d>> previews;

 private:
  FakeControllerOptions o_;
  Command cmd_, bad_;
  ControllerStats stats_;
  long step_ = 0;
};

/// Options for the fakes come from the scenario's `options` mappings.
inline RunComponents MakeFakeComponents(const Scenario& s) {
  RunComponents c;
  FakePlantOptions po;
  po.tau_s = s.plant.options.value("tau_s", 0.2);
  po.noise_m = s.plant.options.value("noise_m", 0.0);
  po.fail_at_s = s.plant.options.value("fail_at_s", -1.0);
  po.crash_at_s = s.plant.options.value("crash_at_s", -1.0);
  po.crash = s.plant.options.value("crash", std::string("segv"));
  po.seed = s.seed;
  po.obstacles = s.obstacles;
  if (s.plant.type != "fake") {
    throw ConfigError(s.source, "plant.type", "unknown plant type '" + s.plant.type + "'");
  }
  if (s.controller.type != "fake_tracker") {
    throw ConfigError(s.source, "controller.type",
                      "unknown controller type '" + s.controller.type + "'");
  }
  auto plant = std::make_unique<FakePlant>(po);
  FakeControllerOptions co;
  co.period_s = s.control_period_s();
  co.lookahead = s.controller.options.value("lookahead", 0);
  co.rate_limit_pa = s.controller.options.value("rate_limit_pa", 1e9);
  co.solve_ms = s.controller.options.value("solve_ms", 1.0);
  co.fallback_every = s.controller.options.value("fallback_every", 0);
  co.bad_every = s.controller.options.value("bad_every", 0);
  const std::string status = s.controller.options.value("status", std::string("solved"));
  co.status = status == "time_limit"        ? SolveStatus::kTimeLimit
              : status == "iteration_limit" ? SolveStatus::kIterationLimit
                                            : SolveStatus::kSolved;
  c.initial_command = Eigen::Vector3d::Zero();
  c.initial = plant->RestState(Eigen::Vector2d::Zero(), c.initial_command);
  c.plant = std::move(plant);
  c.controller = std::make_unique<FakeController>(co);
  c.estimator = std::make_unique<TruthEstimator>();
  c.p_max_pa = kFakePmax;
  return c;
}

}  // namespace softmpc::testing
