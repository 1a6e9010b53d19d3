// `softmpc plant-server`: a plant (cvode, bullet, twin: the scenario's, built as `softmpc run`
// builds it) in wall-clock real time, standing in for a lab's arm, its valve driver and its
// motion capture (docs/realtime.md).
//
// The plant's time follows CLOCK_MONOTONIC from the server's start: before anything else it is
// integrated up to now (in steps of at most the scenario's plant step_s), holding the applied
// command. At the sensor rate it publishes a measurement (the plant's Measure(): the sensor
// model's noise and latency) with capture_ns = now. A command is applied when it arrives, if it
// is accepted (wire.h Receiver: newer than every command applied, well formed, the arm's
// number of chambers, finite), clamped to [0, p_max]; until the first command the initial
// pressures are held. Watchdog: when the newest accepted command is older than
// command_timeout_s, the safe pressures are applied (within one wait of the timeout: the wait
// for a command never exceeds the sensor period) and held until a fresh command comes.
//
// Output (OUT/, written when the server stops: SIGINT, SIGTERM or --duration):
//   plant_log.csv   one row per measurement published: t_s (since start), plant_time_s,
//                   meas_seq, cmd_seq (the command applied, 0 = none yet), cmd_age_s (since it
//                   arrived, -1 = none), safe (1 = the watchdog's safe pressures), tip_x/y/z_m
//                   (true), p_applied0..  (Pa), p_meas0.. (Pa)
//   plant_meta.json the endpoints, counters of the commands received (wire.h), watchdog trips
//                   with their times, the plant's status
#pragma once

#include <Eigen/Core>
#include <string>

#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "realtime/rt_settings.h"
#include "realtime/transport.h"

namespace softmpc::realtime {

struct PlantServerOptions {
  std::string measurements_endpoint = "tcp://127.0.0.1:*";  ///< bound (PUB)
  std::string commands_endpoint = "tcp://127.0.0.1:*";      ///< bound (SUB)
  std::string endpoints_file;  ///< if set, {"measurements": …, "commands": …} written here
  std::string out;             ///< the output directory (created)
  double sensor_rate_hz = 100;
  double command_timeout_s = 0.25;
  /// Safe pressures (Pa): one value for every chamber or one per chamber (vented: 0). The
  /// command takes the arm file's `safe_pressures_pa` where it gives them.
  Eigen::VectorXd safe_pressures_pa = Eigen::VectorXd::Zero(1);
  double duration_s = 0;        ///< 0: until a signal
  double freeze_after_s = -1;   ///< ≥ 0: from then on re-send the last measurement (frozen)
  WireFaults faults;            ///< injected on the measurements sent
  RealtimeSettings rt;
  bool quiet = false;
  bool IsValid(std::string* why) const;
};

/// Reads config/realtime/plant_server.yaml's keys (sensor_rate_hz, command_timeout_s,
/// safe_pressures_pa) into `o`; throws ConfigError naming the file and key.
void ReadPlantServerConfig(const std::string& file, PlantServerOptions* o);

/// The arm file's optional `safe_pressures_pa` (one value broadcast to every chamber, or one per
/// chamber; LoadArmParams checks them against p_max), empty when it gives none. Throws
/// ConfigError on a file LoadArmParams refuses.
Eigen::VectorXd ArmSafePressures(const std::string& arm_file);

/// Runs until StopRequested() (served_controller.h) or the duration; returns the exit status
/// (0, or 3 when the plant's integrator failed). Throws std::runtime_error on a transport or
/// output error, ConfigError on safe pressures of the wrong size.
int RunPlantServer(RunComponents& c, double plant_step_s, const PlantServerOptions& o);

}  // namespace softmpc::realtime
