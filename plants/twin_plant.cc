#include "plants/twin_plant.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "model/actuation.h"
#include "model/kinematics.h"
#include "plants/mismatch.h"

namespace softmpc {
namespace {

// Streams of the twin's random draws (mixed into the seed).
constexpr std::uint64_t kDisturbanceStream = 0x7477696e64697374ULL;
constexpr std::uint64_t kMeasurementStream = 0x7477696e6d656173ULL;
constexpr std::uint64_t kTipStream = 0x7477696e74697070ULL;
constexpr std::uint64_t kArmStream = 0x7477696e61726d73ULL;
// Pieces shorter than this are not integrated (grid points a rounding error away).
constexpr double kMinPiece = 1e-12;

std::string Entries(int n, const char* what) {
  return "must have " + std::to_string(n) + " entries (one per " + what + " of the plant's arm)";
}

// The plant's arm: the mismatched arm, with the twin's valves per chamber when they are on.
ArmModel TwinArm(const ArmModel& controller_arm, const TwinPlantOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument(why);
  // The damping part is one more factor of the mismatch's damping scale.
  MismatchOptions mismatch = o.cvode.mismatch;
  if (o.damping.enabled) mismatch.damping_scale *= o.damping.scale;
  ArmParams params = PlantArmParams(controller_arm.params(), mismatch);
  if (o.arm_variation.enabled) {
    const int ns = static_cast<int>(params.segments.size());
    if (o.arm_variation.stiffness_log_std.size() != ns)
      throw std::invalid_argument("arm_variation.stiffness_log_std " + Entries(ns, "segment"));
    std::mt19937_64 rng(SplitMixSeed(o.cvode.sensor.seed, kArmStream));
    std::normal_distribution<double> normal;
    for (int s = 0; s < ns; ++s)
      params.segments[s].stiffness_nm_per_rad *= std::exp(o.arm_variation.stiffness_log_std[s] * normal(rng));
  }
  const ArmModel arm = ArmModel::FromParams(params);
  const int nq = arm.nq(), nc = arm.num_chambers();
  if (o.disturbance.enabled && o.disturbance.std_nm.size() != nq)
    throw std::invalid_argument("disturbance.std_nm " + Entries(nq, "curvature coordinate"));
  if (o.measurement.enabled && o.measurement.q_noise_rad.size() != nq)
    throw std::invalid_argument("measurement.q_noise_rad " + Entries(nq, "curvature coordinate"));
  const int tip_features = (nq + 1) * (nq + 2) / 2;
  if (o.measurement.enabled && o.measurement.tip_offset.enabled &&
      o.measurement.tip_offset.x_m.size() != tip_features)
    throw std::invalid_argument("measurement.tip_offset.x_m, y_m, z_m must have " +
                                std::to_string(tip_features) +
                                " entries each (1, q_i, q_i q_j for i <= j of the plant's nq = " +
                                std::to_string(nq) + ")");
  if (!o.valve_response.enabled) return arm;
  if (o.valve_response.tau_s.size() != nc)
    throw std::invalid_argument("valve_response.tau_s " + Entries(nc, "chamber"));
  for (int j = 0; j < nc; ++j) {
    params.valves[j].tau_s = o.valve_response.tau_s[j];
    params.valves[j].dead_time_s = o.valve_response.dead_time_s[j];
  }
  return ArmModel::FromParams(params);
}

// The arm whose kinematics make the measured frames: the plant's, without the last connector
// when the measurement leaves it out.
ArmModel FramesModel(const ArmModel& plant, const TwinPlantOptions& o) {
  if (o.measurement.tip_connector) return plant;
  ArmParams p = plant.params();
  p.segments.back().connector_length_m = 0;
  return ArmModel::FromParams(p);
}

CvodePlantOptions InnerOptions(const TwinPlantOptions& o) {
  CvodePlantOptions inner = o.cvode;
  inner.mismatch = MismatchOptions{};  // already applied to the arm
  return inner;
}

ResidualModel TwinResidual(const ArmModel& arm, const TwinPlantOptions& o) {
  if (!o.residual.enabled) return ResidualModel::Zero(arm.nq(), arm.nu());
  ResidualModel r = LoadResidualModel(o.residual.file);
  if (r.nq() != arm.nq() || r.nu() != arm.nu())
    throw std::invalid_argument("residual.file " + o.residual.file + " is for nq = " +
                                std::to_string(r.nq()) + ", nu = " + std::to_string(r.nu()) +
                                "; the plant's arm has nq = " + std::to_string(arm.nq()) +
                                ", nu = " + std::to_string(arm.nu()));
  return r;
}

ColouredNoiseOptions TipNoiseOptions(const TwinPlantOptions& o) {
  ColouredNoiseOptions n;
  const auto& t = o.measurement.tip_offset;
  if (o.measurement.enabled && t.enabled) {
    n.std = t.std_m;
    n.correlation_time_s = t.correlation_time_s;
  }
  n.step_s = o.disturbance.step_s;
  n.seed = SplitMixSeed(o.cvode.sensor.seed, kTipStream);
  return n;
}

ColouredNoiseOptions NoiseOptions(const TwinPlantOptions& o) {
  ColouredNoiseOptions n;
  if (o.disturbance.enabled) {
    n.std = o.disturbance.std_nm;
    n.correlation_time_s = o.disturbance.correlation_time_s;
  }
  n.step_s = o.disturbance.step_s;
  n.seed = SplitMixSeed(o.cvode.sensor.seed, kDisturbanceStream);
  return n;
}

}  // namespace

TwinPlant::TwinPlant(const ArmModel& controller_arm, const TwinPlantOptions& options)
    : options_(options),
      inner_(std::make_unique<CvodePlant>(TwinArm(controller_arm, options), InnerOptions(options))),
      frames_model_(FramesModel(inner_->model(), options)),
      data_(frames_model_.MakeData()),
      data_markers_(frames_model_.MakeData()),
      noise_(NoiseOptions(options)),
      tip_noise_(TipNoiseOptions(options)),
      residual_(TwinResidual(inner_->model(), options)),
      residual_ws_(residual_.MakeWorkspace()) {
  const int nq = inner_->model().nq(), nc = inner_->model().num_chambers();
  force_ = Eigen::VectorXd::Zero(nq);
  residual_r_ = Eigen::VectorXd::Zero(nq);
  residual_u_ = Eigen::VectorXd::Zero(inner_->model().nu());
  p_max_ = Eigen::VectorXd::Constant(nc, inner_->model().params().p_max_pa);
  held_ = inner_->Measure();
  held_q_ = held_markers_q_ = held_previous_q_ = Eigen::VectorXd::Zero(nq);
  if (options_.measurement.velocity_interval_s > 0) {
    // A held frame (a dropout) keeps its previous one: the difference stays what it was.
    held_.previous_frames = held_.frames;
    held_.previous_interval_s = options_.measurement.velocity_interval_s;
  }
  Reset(RestState(Eigen::VectorXd::Zero(nq), Eigen::VectorXd::Zero(nc)));
}

TwinPlant::~TwinPlant() = default;

bool TwinPlant::any_part() const {
  return options_.disturbance.enabled || options_.residual.enabled ||
         options_.valve_response.enabled || options_.measurement.enabled ||
         options_.measurement.velocity_interval_s > 0;  // its history of q on the grid
}

void TwinPlant::ApplyForce() {
  if (!options_.disturbance.enabled && !options_.residual.enabled) return;
  force_.setZero();
  if (options_.disturbance.enabled) {
    noise_.AdvanceTo(time());
    force_ += noise_.value();
  }
  if (options_.residual.enabled) {
    ChamberToPseudo(inner_->model(), inner_->pressures(), residual_u_);
    residual_.Evaluate(inner_->q(), inner_->dq(), residual_u_, residual_ws_, residual_r_);
    force_ += residual_r_;
  }
  inner_->SetGeneralisedForce(force_);
}

Eigen::VectorXd TwinPlant::disturbance() const {
  return options_.disturbance.enabled ? noise_.value()
                                      : Eigen::VectorXd(Eigen::VectorXd::Zero(model().nq()));
}

void TwinPlant::Delivered(const Eigen::VectorXd& c, Eigen::VectorXd* v) const {
  const TwinValveResponseOptions& o = options_.valve_response;
  if (!o.enabled) {
    *v = c;
    return;
  }
  v->resize(c.size());
  for (int j = 0; j < c.size(); ++j) {
    const double raw = o.gain[j] * (c[j] + o.overshoot[j] * (c[j] - lead_[j]));
    (*v)[j] = std::clamp(raw, 0.0, std::min(o.saturation_pa[j], p_max_[j]));
  }
}

StepStatus TwinPlant::Step(double dt, const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw std::invalid_argument("TwinPlant::Step: dt must be > 0");
  StepStatus status = StepStatus::kOk;
  const int nc = static_cast<int>(last_command_.size());
  if (chamber_pressures.size() != nc || !chamber_pressures.allFinite()) {
    status = StepStatus::kCommandRejected;  // the previous command held
  } else {
    last_command_ = chamber_pressures.cwiseMax(0.0).cwiseMin(p_max_);
  }
  if (!any_part()) {
    const StepStatus physics = inner_->Step(dt, last_command_);
    return physics == StepStatus::kOk ? status : physics;
  }
  const PlantState backup = state();
  const double h = options_.disturbance.step_s;
  const double t_end = time() + dt;
  Eigen::VectorXd v;
  double t = time();
  while (t_end - t > kMinPiece) {
    const double next = (std::floor(t / h + 1e-9) + 1) * h;
    // A grid point within rounding of the step's end is the end (no sliver of a piece).
    const double b = next >= t_end - 1e-9 * h ? t_end : next;
    ApplyForce();
    Delivered(last_command_, &v);
    if (inner_->Step(b - t, v) == StepStatus::kIntegratorFailure) {
      Reset(backup);
      return StepStatus::kIntegratorFailure;
    }
    if (options_.valve_response.enabled) {
      for (int j = 0; j < nc; ++j) {
        const double a = std::exp(-(b - t) / options_.valve_response.overshoot_time_s[j]);
        lead_[j] = last_command_[j] + (lead_[j] - last_command_[j]) * a;
      }
    }
    t = b;
    if (options_.measurement.enabled || options_.measurement.velocity_interval_s > 0) Record();
  }
  return status;
}

void TwinPlant::Record() {
  history_.emplace_back(time(), inner_->q());
  // Keep what the latency can still reach, and at least two points.
  const double keep = time() - options_.measurement.latency_s -
                      options_.measurement.velocity_interval_s - 2 * options_.disturbance.step_s;
  while (history_.size() > 2 && history_[1].first < keep) history_.pop_front();
}

Eigen::VectorXd TwinPlant::DelayedQ(double t) const {
  if (history_.empty()) return inner_->q();
  if (t <= history_.front().first) return history_.front().second;
  for (std::size_t i = 1; i < history_.size(); ++i) {
    const auto& [t1, q1] = history_[i];
    if (t <= t1) {
      const auto& [t0, q0] = history_[i - 1];
      const double w = t1 > t0 ? (t - t0) / (t1 - t0) : 1.0;
      return (1 - w) * q0 + w * q1;
    }
  }
  return history_.back().second;
}

void TwinPlant::SegmentEnds(const Eigen::VectorXd& q, ArmData* data,
                            std::vector<Eigen::Isometry3d>* frames) const {
  const ArmModel& m = frames_model_;
  Kinematics(m, *data, q);
  (*frames)[0] = data->frames[0];
  for (int s = 0; s < m.num_segments(); ++s)
    (*frames)[s + 1] = data->frames[data->frame_of_segment_end[s]];
}

void TwinPlant::Frames(const Eigen::VectorXd& q, const Eigen::VectorXd& q_markers) {
  const ArmModel& m = frames_model_;
  SegmentEnds(q, &data_, &held_.frames);
  if (!options_.measurement.enabled) return;
  if (options_.measurement.tip_from_markers) {
    // Motion capture's tip: where its markers are, without the curvature estimate's noise.
    Kinematics(m, data_markers_, q_markers);
    held_.frames.back().translation() =
        data_markers_.frames[data_markers_.frame_of_segment_end[m.num_segments() - 1]]
            .translation();
  }
  const auto& t = options_.measurement.tip_offset;
  if (!t.enabled) return;
  // Where motion capture put the tip, against the kinematics of the q it gave (the noise as
  // last advanced, so that a restored twin holds the same frames).
  const Eigen::VectorXd f = QuadraticFeatures(q);
  held_.frames.back().translation() +=
      Eigen::Vector3d(t.x_m.dot(f), t.y_m.dot(f), t.z_m.dot(f)) + tip_noise_.value();
}

const Measurement& TwinPlant::Measure() {
  const Measurement& truth = inner_->Measure();
  const TwinMeasurementOptions& o = options_.measurement;
  if (!o.enabled) {
    inner_q_ = truth.q_true;
    if (o.tip_connector && o.velocity_interval_s == 0) return truth;
    if (!sampled_ || truth.time_s != last_sample_time_) {
      // Only the lab's tip: the true q's frames without the last connector.
      if (o.tip_connector) {
        held_.frames = truth.frames;
      } else {
        Frames(truth.q_true, truth.q_true);
      }
      if (o.velocity_interval_s > 0) {  // the true q's frame Δ before
        held_previous_q_ = DelayedQ(truth.time_s - o.velocity_interval_s);
        PreviousFrames();
      }
      Hold(truth);
    }
    return held_;
  }
  if (sampled_ && truth.time_s == last_sample_time_) return held_;
  std::mt19937_64 rng(SplitMixSeed(SplitMixSeed(options_.cvode.sensor.seed, kMeasurementStream),
                                   static_cast<std::uint64_t>(sample_index_)));
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double since = sampled_ ? truth.time_s - last_sample_time_ : 0.0;
  bool frozen = sampled_ && truth.time_s < dropout_until_;
  if (sampled_ && !frozen && o.dropout_rate_hz > 0) {
    const double start = 1.0 - std::exp(-o.dropout_rate_hz * since);
    if (uniform(rng) < start) {
      std::exponential_distribution<double> duration(1.0 / std::max(o.dropout_mean_s, 1e-9));
      dropout_until_ = truth.time_s + duration(rng);
      frozen = true;
    }
  }
  if (!frozen) {
    held_markers_q_ = DelayedQ(truth.time_s - o.latency_s);
    held_q_ = held_markers_q_;
    for (int i = 0; i < held_q_.size(); ++i) held_q_[i] += o.q_noise_rad[i] * normal(rng);
    if (o.tip_offset.enabled) tip_noise_.AdvanceTo(truth.time_s);
    Frames(held_q_, held_markers_q_);
    if (o.velocity_interval_s > 0) {
      // The frame before, with its own noise (drawn after this frame's, so that the streams of
      // a twin without it are unchanged).
      held_previous_q_ = DelayedQ(truth.time_s - o.latency_s - o.velocity_interval_s);
      for (int i = 0; i < held_previous_q_.size(); ++i)
        held_previous_q_[i] += o.q_noise_rad[i] * normal(rng);
      PreviousFrames();
    }
  }
  Hold(truth);
  sample_index_ += 1;
  return held_;
}

void TwinPlant::PreviousFrames() {
  SegmentEnds(held_previous_q_, &data_markers_, &held_.previous_frames);
}

void TwinPlant::Hold(const Measurement& truth) {
  held_.time_s = truth.time_s;
  held_.chamber_pressures = truth.chamber_pressures;
  held_.q_true = truth.q_true;
  held_.dq_true = truth.dq_true;
  last_sample_time_ = truth.time_s;
  sampled_ = true;
}

std::vector<double> TwinPlant::Tail() const {
  std::vector<double> v;
  noise_.AppendState(&v);
  tip_noise_.AppendState(&v);
  for (int j = 0; j < lead_.size(); ++j) v.push_back(lead_[j]);
  for (int j = 0; j < last_command_.size(); ++j) v.push_back(last_command_[j]);
  v.push_back(sample_index_);
  v.push_back(last_sample_time_);
  v.push_back(dropout_until_);
  v.push_back(sampled_ ? 1.0 : 0.0);
  for (int i = 0; i < held_q_.size(); ++i) v.push_back(held_q_[i]);
  for (int i = 0; i < held_markers_q_.size(); ++i) v.push_back(held_markers_q_[i]);
  for (int i = 0; i < held_previous_q_.size(); ++i) v.push_back(held_previous_q_[i]);
  v.push_back(static_cast<double>(history_.size()));
  for (const auto& [t, q] : history_) {
    v.push_back(t);
    for (int i = 0; i < q.size(); ++i) v.push_back(q[i]);
  }
  return v;
}

namespace {
// [inner size, the inner plant's values, the twin's tail] (the inner size varies: its delay
// lines hold the pending commands).
PlantState Join(const PlantState& inner, const std::vector<double>& tail) {
  const Eigen::Index n = inner.values.size();
  PlantState s{TwinPlant::kName, inner.time_s,
               Eigen::VectorXd(1 + n + static_cast<Eigen::Index>(tail.size()))};
  s.values[0] = static_cast<double>(n);
  s.values.segment(1, n) = inner.values;
  for (std::size_t i = 0; i < tail.size(); ++i)
    s.values[1 + n + static_cast<Eigen::Index>(i)] = tail[i];
  return s;
}
}  // namespace

PlantState TwinPlant::state() const { return Join(inner_->state(), Tail()); }

PlantState TwinPlant::RestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) const {
  return MovingState(q, Eigen::VectorXd::Zero(q.size()), chamber_pressures, chamber_pressures);
}

PlantState TwinPlant::MovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                                  const Eigen::Ref<const Eigen::VectorXd>& dq,
                                  const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures,
                                  const Eigen::Ref<const Eigen::VectorXd>& held_command) const {
  const PlantState inner = inner_->MovingState(q, dq, chamber_pressures, held_command);
  ColouredNoise noise(noise_.options()), tip_noise(tip_noise_.options());
  std::vector<double> v;
  noise.AppendState(&v);
  tip_noise.AppendState(&v);
  for (int j = 0; j < held_command.size(); ++j) v.push_back(held_command[j]);  // lead at rest
  for (int j = 0; j < held_command.size(); ++j) v.push_back(held_command[j]);  // command
  v.insert(v.end(), {0.0, 0.0, 0.0, 0.0});  // sample index, last sample, dropout end, sampled
  for (int i = 0; i < q.size(); ++i) v.push_back(q[i]);  // held q
  for (int i = 0; i < q.size(); ++i) v.push_back(q[i]);  // held q of the tip markers
  for (int i = 0; i < q.size(); ++i) v.push_back(q[i]);  // held q of the previous frames
  v.push_back(1.0);                                      // history: (0, q)
  v.push_back(0.0);
  for (int i = 0; i < q.size(); ++i) v.push_back(q[i]);
  return Join(inner, v);
}

void TwinPlant::ReadTail(const Eigen::VectorXd& values, int pos) {
  const int nq = inner_->model().nq(), nc = inner_->model().num_chambers();
  auto need = [&](int n) {
    if (pos + n > values.size()) throw std::invalid_argument("TwinPlant::Reset: state too short");
  };
  ColouredNoise noise = noise_, tip_noise = tip_noise_;
  noise.ReadState(values, &pos);
  tip_noise.ReadState(values, &pos);
  need(2 * nc + 4 + 3 * nq + 1);
  Eigen::VectorXd lead = values.segment(pos, nc), command = values.segment(pos + nc, nc);
  pos += 2 * nc;
  const double index = values[pos], last = values[pos + 1], until = values[pos + 2];
  const bool sampled = values[pos + 3] != 0;
  pos += 4;
  Eigen::VectorXd held_q = values.segment(pos, nq), held_markers_q = values.segment(pos + nq, nq),
                  held_previous_q = values.segment(pos + 2 * nq, nq);
  pos += 3 * nq;
  const double count = values[pos++];
  if (!(count >= 0) || count != std::floor(count) || pos + count * (1 + nq) != values.size())
    throw std::invalid_argument("TwinPlant::Reset: malformed measurement history");
  std::deque<std::pair<double, Eigen::VectorXd>> history;
  for (int k = 0; k < static_cast<int>(count); ++k, pos += 1 + nq)
    history.emplace_back(values[pos], values.segment(pos + 1, nq));
  if (!lead.allFinite() || !command.allFinite() || !held_q.allFinite() ||
      !held_markers_q.allFinite() || !held_previous_q.allFinite())
    throw std::invalid_argument("TwinPlant::Reset: non-finite state");
  noise_ = noise;
  tip_noise_ = tip_noise;
  lead_ = lead;
  last_command_ = command;
  sample_index_ = index;
  last_sample_time_ = last;
  dropout_until_ = until;
  sampled_ = sampled;
  held_q_ = held_q;
  held_markers_q_ = held_markers_q;
  held_previous_q_ = held_previous_q;
  history_ = std::move(history);
}

void TwinPlant::Reset(const PlantState& initial) {
  if (initial.plant != kName)
    throw std::invalid_argument("TwinPlant::Reset: a state of plant '" + initial.plant + "'");
  const double n = initial.values.size() > 0 ? initial.values[0] : -1;
  if (!(n >= 0) || n != std::floor(n) || 1 + n > initial.values.size())
    throw std::invalid_argument("TwinPlant::Reset: malformed state (inner plant's size)");
  const int inner_size = static_cast<int>(n);
  const PlantState before = inner_->state();
  inner_->Reset(
      PlantState{CvodePlant::kName, initial.time_s, initial.values.segment(1, inner_size)});
  try {
    ReadTail(initial.values, 1 + inner_size);
  } catch (...) {
    inner_->Reset(before);
    throw;
  }
  // A state made at t = 0 (RestState, MovingState) and restored at another time: its one
  // history point is now.
  if (history_.size() == 1 && history_[0].first < initial.time_s)
    history_[0].first = initial.time_s;
  ApplyForce();
  if (options_.measurement.enabled) Frames(held_q_, held_markers_q_);
  if (!held_.previous_frames.empty()) PreviousFrames();
}

}  // namespace softmpc
