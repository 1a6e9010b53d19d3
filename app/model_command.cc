// `softmpc model`: inspect the arm model at one state (kinematics, dynamics, linear model).
#include <fmt/core.h>
#include <fmt/ranges.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/command_registry.h"
#include "model/inspection.h"

namespace softmpc::app {
namespace {

struct ModelArgs {
  std::string arm = "config/arms/sopra.yaml";
  std::string q, dq;
  double ts = kInspectionDefaultTs_s;
  bool json = false;
  bool pressure_states = false;
};

// Parses "a,b,c" into exactly n finite numbers; throws with a message naming the flag.
Eigen::VectorXd ParseVector(const std::string& flag, const std::string& text, int n) {
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    double v;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      throw UsageError(fmt::format("{}: '{}' is not a number", flag, item));
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (used != item.size()) throw UsageError(fmt::format("{}: '{}' is not a number", flag, item));
    if (!std::isfinite(v)) throw UsageError(fmt::format("{}: '{}' is not finite", flag, item));
    values.push_back(v);
  }
  if (static_cast<int>(values.size()) != n) {
    throw UsageError(
        fmt::format("{}: expected {} comma-separated values (2 per PCC section), got {}", flag, n,
                    values.size()));
  }
  return Eigen::Map<Eigen::VectorXd>(values.data(), n);
}

nlohmann::json Rows(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (int j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json Vec(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

void PrintMatrix(const std::string& name, const Eigen::MatrixXd& m) {
  fmt::print("{} ({}x{}):\n", name, m.rows(), m.cols());
  for (int i = 0; i < m.rows(); ++i) {
    fmt::print("  ");
    for (int j = 0; j < m.cols(); ++j) fmt::print("{:>13.6g}", m(i, j));
    fmt::print("\n");
  }
}

int RunModel(const ModelArgs& args) {
  const std::string arm_path = ResolveResource(args.arm);
  const ArmModel model = ArmModel::FromYaml(arm_path);
  const Eigen::VectorXd q = ParseVector("--q", args.q, model.nq());
  const Eigen::VectorXd dq =
      args.dq.empty() ? Eigen::VectorXd::Zero(model.nq()) : ParseVector("--dq", args.dq, model.nq());
  if (!(args.ts > 0) || !std::isfinite(args.ts)) throw UsageError("--ts: must be > 0");
  // InspectModel refuses a curvature beyond a full turn or a rate beyond 1e4 rad/s; its message
  // names the flag here.
  ModelInspection r;
  try {
    r = InspectModel(model, q, dq, args.ts, args.pressure_states);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--") + e.what());
  }
  if (!r.tip.allFinite() || !r.B.allFinite() || !r.Ad.allFinite())
    throw std::runtime_error("the model is not finite at this state (--q, --dq, --ts)");

  if (args.json) {
    nlohmann::json out;
    out["arm"] = arm_path;
    out["units"] = "SI (m, rad, s, Pa, N·m)";
    out["q"] = Vec(q);
    out["dq"] = Vec(dq);
    out["ts"] = args.ts;
    out["tip"] = Vec(r.tip);
    nlohmann::json frames = nlohmann::json::array();
    for (const auto& f : r.frames) {
      frames.push_back({{"position", Vec(f.translation())}, {"rotation", Rows(f.linear())}});
    }
    out["frames"] = frames;
    out["tip_jacobian"] = Rows(r.tip_jacobian);
    out["B"] = Rows(r.B);
    out["c"] = Vec(r.c);
    out["g"] = Vec(r.g);
    out["K"] = Rows(r.K);
    out["D"] = Rows(r.D);
    out["A"] = Rows(r.A);
    out["Ad"] = Rows(r.Ad);
    out["Bd"] = Rows(r.Bd);
    out["wd"] = Vec(r.wd);
    fmt::print("{}\n", out.dump(2));
    return 0;
  }
  fmt::print("arm {} ({} segments, {} sections, nq = {}), SI units\n", arm_path,
             model.num_segments(), model.num_sections(), model.nq());
  fmt::print("q  = [{:.6g}]\ndq = [{:.6g}]\n", fmt::join(q, ", "), fmt::join(dq, ", "));
  fmt::print("tip = [{:.6f}, {:.6f}, {:.6f}] m\n", r.tip.x(), r.tip.y(), r.tip.z());
  fmt::print("frames (world position, m):\n");
  for (std::size_t i = 0; i < r.frames.size(); ++i) {
    const auto p = r.frames[i].translation();
    fmt::print("  {:2d}: [{:.6f}, {:.6f}, {:.6f}]\n", i, p.x(), p.y(), p.z());
  }
  PrintMatrix("tip Jacobian dE/dq", r.tip_jacobian);
  PrintMatrix("B", r.B);
  PrintMatrix("c", r.c);
  PrintMatrix("g", r.g);
  PrintMatrix("K", r.K);
  PrintMatrix("D", r.D);
  PrintMatrix("A", r.A);
  fmt::print("zero-order hold, Ts = {} s{}\n", args.ts, args.pressure_states ? ", pressure states" : "");
  PrintMatrix("Ad", r.Ad);
  PrintMatrix("Bd", r.Bd);
  PrintMatrix("wd", r.wd);
  return 0;
}

const CommandRegistrar kModel("model", [](CLI::App& parent) {
  auto args = std::make_shared<ModelArgs>();
  CLI::App* sub = parent.add_subcommand("model", "Print the arm model (frames, B, c, g, K, D, A, Ad, Bd, wd) at one state");
  sub->add_option("--arm", args->arm, "Arm YAML file")->capture_default_str();
  sub->add_option("--q", args->q, "Curvatures θx,θy per section (rad), comma-separated")->required();
  sub->add_option("--dq", args->dq, "Curvature rates (rad/s), comma-separated; default 0");
  sub->add_option("--ts", args->ts, "Sample time of the discretisation (s)")->capture_default_str();
  sub->add_flag("--pressure-states", args->pressure_states, "Include the pseudo-pressure lag states");
  sub->add_flag("--json", args->json, "Print JSON (matrices as row lists)");
  return CommandHandle{sub, [args] { return RunModel(*args); }};
});

}  // namespace
}  // namespace softmpc::app
