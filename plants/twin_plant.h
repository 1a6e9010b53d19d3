// TwinPlant: a twin of the real SoPrA, checked against the lab's real closed-loop runs. The arm
// identified from the real logs, integrated by the cvode plant (CvodePlant, which it drives), with
// the parts the real arm shows and the identified model leaves out, each fitted from data/sopra
// (`softmpc identify --fit twin`, `--fit residual`, the figure twin_damping) and each switchable
// (config/plants/twin.yaml):
//
//   damping         the arm's bending damping times a scale (fitted in closed loop on replays of
//                   the fit logs: the identified damping leaves out the real arm's 2 Hz swing);
//   arm_variation   the arm from run to run: each segment's bending stiffness times e^(σ_s z_s),
//                   z_s standard normal drawn once per plant from its seed (σ_s from the spread of
//                   the fit logs' own stiffness fits);
//   disturbance     the unexplained motion: a generalised force d per curvature coordinate,
//                   B q̈ + c + g + K q + D q̇ = A_p p + d, d coloured noise (common/coloured_noise.h)
//                   held on a grid of step_s;
//   residual        its systematic part: d also gets the learned residual r(q, q̇, C p)
//                   (model/residual_model.h) of the plant's state at each grid point, held over
//                   the grid piece;
//   valve_response  per chamber, the command c delivered as v = clamp(g (c + k (c − f)), 0, p_sat)
//                   with f a first-order low-pass of c (time constant τo, updated exactly on the
//                   grid, v held over each grid step), then the dead time and first-order lag of
//                   its own (tau_s, dead_time_s) instead of the arm file's;
//   measurement     the frames the estimator gets are the kinematics of q measured latency_s ago
//                   (linear between the plant's steps) plus white noise per coordinate; dropouts
//                   start as a Poisson process and last exponential times, the last frames held;
//                   with tip_connector off the tip frame leaves the last connector out (the lab's
//                   kinematics of its logged tip); tip_offset moves the measured tip frame's
//                   position by a quadratic of the measured q plus coloured noise: where motion
//                   capture put the tip against the kinematics of the q it gave, as fitted.
//
// Every random draw is seeded from (options.cvode.sensor.seed, a stream, an index), so a run is
// reproducible, another seed gives another run, and a restored state continues exactly. With
// every part off (and the tip connector measured) the twin is the cvode plant on the same arm,
// step for step and bit for bit.
//
// PlantState.values: the size of the inner cvode plant's state, its values, then the noise state (1
// + nq), the tip noise's state (1 + 3, or 1 + 0 with tip_offset off), the lead states f (nc), the last command (nc), the measurement's [sample index, last
// sample time, dropout end, sampled flag], its held q (nq), the held q of the tip markers (nq), and
// the latency history [count, (t, q)…].
#pragma once

#include <Eigen/Core>
#include <deque>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/coloured_noise.h"
#include "model/arm_data.h"
#include "model/arm_model.h"
#include "model/residual_model.h"
#include "plants/cvode_plant.h"
#include "plants/options.h"
#include "plants/plant.h"

namespace softmpc {

class TwinPlant final : public Plant {
 public:
  static constexpr const char* kName = "twin";

  /// The plant's arm is `controller_arm` changed by options.cvode.mismatch (the shipped file names
  /// the identified arm). Throws std::invalid_argument ("KEY must …") on invalid options, among
  /// them lists whose length is not the arm's nq (disturbance, noise) or chamber count (valves).
  TwinPlant(const ArmModel& controller_arm, const TwinPlantOptions& options);
  ~TwinPlant() override;

  void Reset(const PlantState& initial) override;
  PlantState RestState(const Eigen::Ref<const Eigen::VectorXd>& q,
                       const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) const override;
  PlantState MovingState(const Eigen::Ref<const Eigen::VectorXd>& q,
                         const Eigen::Ref<const Eigen::VectorXd>& dq,
                         const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures,
                         const Eigen::Ref<const Eigen::VectorXd>& held_command) const override;
  StepStatus Step(double dt, const Eigen::Ref<const Eigen::VectorXd>& chamber_pressures) override;
  const Measurement& Measure() override;
  PlantState state() const override;
  double time() const override { return inner_->time(); }
  int num_segments() const override { return inner_->num_segments(); }
  const std::vector<Contact>& contacts() const override { return inner_->contacts(); }
  std::string name() const override { return kName; }
  bool SetTipForce(const Eigen::Vector3d& force_n) override { return inner_->SetTipForce(force_n); }

  const TwinPlantOptions& options() const { return options_; }
  /// The plant's own arm (the identified one with the twin's valves).
  const ArmModel& model() const { return inner_->model(); }
  /// The cvode plant it drives (the true state: q(), dq(), pressures()).
  const CvodePlant& inner() const { return *inner_; }
  /// The coloured disturbance force acting now, without the residual (zero with the disturbance off).
  Eigen::VectorXd disturbance() const;
  /// The curvature the last measurement's frames were made from (measurement on; else q()).
  const Eigen::VectorXd& measured_q() const {
    return options_.measurement.enabled ? held_q_ : inner_q_;
  }
  /// Whether any of the parts is on, or the previous frames asked for (off: the cvode plant itself).
  bool any_part() const;

 private:
  // The command the valves deliver to the lag now, from the command c and the lead state f.
  void Delivered(const Eigen::VectorXd& c, Eigen::VectorXd* v) const;
  void Record();
  // The generalised force over the grid piece starting now: the noise's value plus the residual
  // at the inner plant's state.
  void ApplyForce();
  Eigen::VectorXd DelayedQ(double t) const;
  // The measured frames: the kinematics of q (the estimator reads their rotations); with
  // tip_from_markers the tip frame's position is that of q_markers (the delayed true q).
  void Frames(const Eigen::VectorXd& q, const Eigen::VectorXd& q_markers);
  // frames[0] the base, frames[s + 1] the end of segment s: the kinematics of q on the frames'
  // model, computed in *data.
  void SegmentEnds(const Eigen::VectorXd& q, ArmData* data,
                   std::vector<Eigen::Isometry3d>* frames) const;
  // The previous motion-capture frames (measurement.velocity_interval_s > 0): the kinematics of
  // held_previous_q_ (their rotations are what an estimator differentiates).
  void PreviousFrames();
  // The held measurement takes the truth's time, pressures and true state (its frames are set).
  void Hold(const Measurement& truth);
  std::vector<double> Tail() const;
  void ReadTail(const Eigen::VectorXd& values, int pos);

  TwinPlantOptions options_;
  std::unique_ptr<CvodePlant> inner_;
  ArmModel frames_model_;  // the plant's arm, the tip connector left out with tip_connector off
  ArmData data_, data_markers_;
  ColouredNoise noise_;
  ColouredNoise tip_noise_;  // the measured tip's coloured offset (measurement.tip_offset)
  ResidualModel residual_;
  ResidualWorkspace residual_ws_;
  Eigen::VectorXd force_, residual_u_, residual_r_;
  Eigen::VectorXd lead_, last_command_, p_max_;
  // Measurement.
  Measurement held_;
  Eigen::VectorXd held_q_, held_markers_q_, held_previous_q_, inner_q_;
  double sample_index_ = 0, last_sample_time_ = 0, dropout_until_ = 0;
  bool sampled_ = false;
  std::deque<std::pair<double, Eigen::VectorXd>> history_;
};

}  // namespace softmpc
