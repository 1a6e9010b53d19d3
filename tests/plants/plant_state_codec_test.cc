// PackPlantState / UnpackPlantState: the shared tail of every plant's state, round trip and
// refusal of states of the wrong plant, time or size.
#include "plants/plant_state_codec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace softmpc {
namespace {

using ::testing::HasSubstr;

ActuatorOptions TwoSegmentValves() {
  ActuatorOptions o;
  o.tau_s = {0.05, 0.06, 0.07, 0.05, 0.06, 0.07};
  o.dead_time_s = {0.013, 0.02, 0.0, 0.013, 0.02, 0.037};
  o.p_max_pa = 65000;
  return o;
}

SensorOptions NoisySensor() {
  SensorOptions o;
  o.rate_hz = 100;
  o.position_noise_m = 1e-3;
  o.rotation_noise_rad = 1e-2;
  o.pressure_noise_pa = 100;
  o.seed = 5;
  return o;
}

// A state with every part away from its default: random own values and tip force, commands
// still in the valves' delay lines, a sensor that has sampled a random truth.
struct RandomState {
  std::vector<double> own;
  Eigen::Vector3d tip_force;
  Actuator actuator{TwoSegmentValves()};
  Sensor sensor{NoisySensor(), 3, 6, 4};

  explicit RandomState(unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 19; ++i) own.push_back(u(rng));
    tip_force = Eigen::Vector3d(u(rng), u(rng), u(rng));
    actuator.Reset(0, Eigen::VectorXd::Constant(6, 20000));
    for (int k = 0; k < 3; ++k) {
      actuator.Command(0.01 * k, (Eigen::VectorXd::Random(6).array() + 1) * 30000);
      actuator.Advance(0.01 * k, 0.01 * (k + 1));
    }
    Measurement& truth = sensor.truth();
    truth.time_s = 0.03;
    for (auto& f : truth.frames) f.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
    truth.chamber_pressures = actuator.pressure();
    truth.q_true = Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng));
    truth.dq_true = Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng));
    sensor.Sample();
  }
  PlantState Pack() const {
    return PackPlantState("cvode", 0.03, own, tip_force, actuator, sensor);
  }
};

TEST(PlantStateCodec, UnpackIsTheInverseOfPack) {
  const RandomState a(11);
  const PlantState packed = a.Pack();
  // Fresh parts built with the same options, as a plant's Reset reads into.
  RandomState b(12);
  const Eigen::VectorXd own = UnpackPlantState("test", "cvode", packed, 19, &b.tip_force,
                                               &b.actuator, &b.sensor);
  EXPECT_EQ(std::vector<double>(own.data(), own.data() + own.size()), a.own);
  EXPECT_EQ(b.tip_force, a.tip_force);
  EXPECT_EQ(b.actuator.pressure(), a.actuator.pressure());
  EXPECT_EQ(b.actuator.last_command(), a.actuator.last_command());
  EXPECT_EQ(b.sensor.measurement().frames[2].matrix(), a.sensor.measurement().frames[2].matrix());
  // Packing what was unpacked writes the same state, delay lines and sensor included.
  b.own = a.own;
  EXPECT_EQ(b.Pack().values, packed.values);
}

TEST(PlantStateCodec, RefusesAnotherPlantsStateATimeNotFiniteAndTheWrongSize) {
  RandomState a(3);
  const PlantState packed = a.Pack();
  auto message = [&](const PlantState& s) -> std::string {
    RandomState into(4);
    try {
      UnpackPlantState("Codec::Reset", "cvode", s, 19, &into.tip_force, &into.actuator,
                       &into.sensor);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "accepted";
  };
  PlantState s = packed;
  s.plant = "bullet";
  EXPECT_EQ(message(s), "Codec::Reset: state written by plant 'bullet'");
  s = packed;
  s.time_s = NAN;
  EXPECT_THAT(message(s), HasSubstr("Codec::Reset: malformed state (time_s not finite)"));
  s = packed;
  s.values.conservativeResize(10);
  EXPECT_EQ(message(s),
            "Codec::Reset: malformed state (10 values, fewer than the plant's own 19 and the tip "
            "force's 3)");
  s = packed;
  s.values.conservativeResize(packed.values.size() - 1);  // the sensor's last value missing
  EXPECT_EQ(message(s), "Codec::Reset: malformed state (sensor state truncated)");
  const int n = static_cast<int>(packed.values.size());
  s = packed;
  s.values.conservativeResize(n + 1);
  s.values[n] = 0;
  EXPECT_EQ(message(s), "Codec::Reset: malformed state (" + std::to_string(n + 1) + " values, " +
                            std::to_string(n) + " expected)");
  EXPECT_EQ(message(packed), "accepted");
}

}  // namespace
}  // namespace softmpc
