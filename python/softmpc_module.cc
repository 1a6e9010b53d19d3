// The compiled part of the Python module `softmpc` (docs/python.md): the arm model, plants,
// controllers, estimators, scenarios and their components, runs and suites, and the command
// line's identify, each through the C++ code the command line uses. python/softmpc/__init__.py
// is the public face; the names it wraps start with an underscore here.
//
// The GIL is released around every call that integrates, solves, runs or fits. Ipopt (MUMPS) is
// not thread-safe, so the compute() of controllers whose back-end is Ipopt is serialised by one
// lock of this module; the structured back-ends (rti, sqp) and quasi_static run concurrently.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <yaml-cpp/yaml.h>

#include <sys/mman.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <memory>
#include <mutex>
#include <new>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "app/command_line.h"
#include "app/work_limits_option.h"
#include "common/json_reader.h"
#include "controllers/controller.h"
#include "controllers/factory.h"
#include "controllers/mpc_controller.h"
#include "experiments/cancellation.h"
#include "experiments/components.h"
#include "experiments/reference.h"
#include "experiments/run_log.h"
#include "experiments/runner.h"
#include "experiments/scenario.h"
#include "model/arm_model.h"
#include "model/inspection.h"
#include "plants/plant.h"
#include "reports/workflow.h"

namespace py = pybind11;

namespace softmpc::python {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::mutex& PyIpoptLock() {
  static std::mutex lock;
  return lock;
}

// softmpc.ClampWarning (a UserWarning): plant.step clamped a command into [0, p_max]. Created
// when the module is imported and never freed (a static py::object would outlive the
// interpreter).
PyObject* g_clamp_warning = nullptr;

// --- text for reprs and messages ---------------------------------------------------------

std::string Num(double v, int digits = 6) {
  char text[40];
  std::snprintf(text, sizeof text, "%.*g", digits, v);
  return text;
}

// A vector as [a, b, c] (4 significant digits; the first 6 of a long one and its size).
std::string Vec(const Eigen::VectorXd& v) {
  const Eigen::Index n = v.size(), shown = n <= 8 ? n : 6;
  std::string s = "[";
  for (Eigen::Index i = 0; i < shown; ++i) s += (i ? ", " : "") + Num(v[i], 4);
  if (shown < n) s += ", ... (" + std::to_string(n) + " values)";
  return s + "]";
}

std::string Quoted(const std::string& s) { return py::repr(py::str(s)).cast<std::string>(); }

// Python dicts cross as JSON text (json.dumps on the Python side): one conversion, exact for
// numbers (shortest round-trip repr).
nlohmann::json PyParseJson(const std::string& text) { return nlohmann::json::parse(text); }

py::object PyToPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

// A document given as a YAML file (path) or as JSON text of a dict, with its name for errors.
struct Document {
  nlohmann::json json;
  std::string source;
};

Document PyReadDocument(const std::string& path_or_json, bool is_path, const std::string& what) {
  if (!is_path) return {PyParseJson(path_or_json), "<" + what + " dict>"};
  // The project's one YAML loader: a missing file, a syntax error or a repeated key is a
  // ConfigError naming it, as on the command line.
  const std::string file = app::ResolveResource(path_or_json);
  return {LoadYamlFileAsJson(file), file};
}

ArmModel PyLoadArm(const std::string& path) { return ArmModel::FromYaml(app::ResolveResource(path)); }

// --- model -------------------------------------------------------------------------------

py::dict PyModelAt(const ArmModel& model, const std::string& arm_path, const Eigen::VectorXd& q,
                 const std::optional<Eigen::VectorXd>& dq, double ts, bool pressure_states) {
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.nq());
  ModelInspection r;
  {
    py::gil_scoped_release release;
    r = InspectModel(model, q, dq ? *dq : zero, ts, pressure_states);
  }
  py::dict out;
  out["arm"] = arm_path;
  out["units"] = "SI (m, rad, s, Pa, N·m)";
  out["q"] = r.q;
  out["dq"] = r.dq;
  out["ts"] = r.ts;
  out["tip"] = Eigen::VectorXd(r.tip);
  py::list frames;
  for (const auto& f : r.frames) {
    py::dict frame;
    frame["position"] = Eigen::VectorXd(f.translation());
    frame["rotation"] = RowMatrix(f.linear());
    frames.append(frame);
  }
  out["frames"] = frames;
  out["tip_jacobian"] = RowMatrix(r.tip_jacobian);
  out["B"] = RowMatrix(r.B);
  out["c"] = r.c;
  out["g"] = r.g;
  out["K"] = RowMatrix(r.K);
  out["D"] = RowMatrix(r.D);
  out["A"] = RowMatrix(r.A);
  out["Ad"] = RowMatrix(r.Ad);
  out["Bd"] = RowMatrix(r.Bd);
  out["wd"] = r.wd;
  return out;
}

// An arm model with the file it came from.
struct PyArm {
  ArmModel model;
  std::string path;
};

// --- plants, estimators, controllers ------------------------------------------------------

py::dict PyMeasurementDict(const Measurement& m) {
  py::dict d;
  d["time_s"] = m.time_s;
  std::vector<RowMatrix> frames;
  for (const auto& f : m.frames) frames.push_back(f.matrix());
  d["frames"] = frames;
  d["chamber_pressures"] = m.chamber_pressures;
  d["q_true"] = m.q_true;
  d["dq_true"] = m.dq_true;
  d["tip"] = Eigen::VectorXd(MeasuredTip(m));
  return d;
}

Eigen::VectorXd PyTip3(const std::optional<Eigen::VectorXd>& tip) {
  if (!tip) return Eigen::Vector3d::Constant(NAN);
  if (tip->size() != 3) throw std::invalid_argument("observation tip: expected 3 values (m)");
  return *tip;
}

std::string PyStatusName(StepStatus s) { return ToString(s); }

py::dict PyStatsDict(const ControllerStats& s) {
  py::dict d;
  d["status"] = std::string(ToString(s.status));
  d["iterations"] = s.iterations;
  d["solve_time_s"] = s.solve_time_s;
  d["prepare_time_s"] = s.prepare_time_s;
  d["model_time_s"] = s.model_time_s;
  d["discretize_time_s"] = s.discretize_time_s;
  d["dare_time_s"] = s.dare_time_s;
  d["solver_time_s"] = s.solver_time_s;
  d["fallback"] = s.fallback;
  d["fallback_count"] = s.fallback_count;
  d["active_constraints"] = s.active_constraints;
  d["saturated"] = s.saturated;
  return d;
}

ReferencePreview PyPreview(const RowMatrix& points) {
  if (points.cols() != 3 || points.rows() < 1)
    throw std::invalid_argument("reference_preview: expected an (N + 1) x 3 array of tip points (m)");
  ReferencePreview p;
  for (int i = 0; i < points.rows(); ++i) {
    if (!points.row(i).allFinite())
      throw std::invalid_argument("reference_preview[" + std::to_string(i) + "] = " +
                                  Vec(points.row(i).transpose()) +
                                  ": tip points must be finite (m)");
    p.points.emplace_back(points.row(i).transpose());
  }
  return p;
}

// A plant with the chamber pressure limit its commands are clamped to (the arm's p_max).
struct PyPlant {
  std::unique_ptr<Plant> plant;
  double p_max_pa = 0;
};

std::string PyStep(PyPlant& p, const Eigen::VectorXd& pressures, double dt) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw std::invalid_argument("dt: must be > 0 (s), got " + Num(dt));
  const int nc = 3 * p.plant->num_segments();
  if (pressures.size() != nc)
    throw std::invalid_argument("pressures: expected " + std::to_string(nc) +
                                " chamber pressures (Pa), got " + std::to_string(pressures.size()));
  // A non-finite command would be refused by the plant (the previous one held, the status
  // command_rejected): from Python that is a caller's mistake, said at once.
  for (int j = 0; j < nc; ++j) {
    if (!std::isfinite(pressures[j]))
      throw std::invalid_argument("pressures[" + std::to_string(j) + "] = " + Num(pressures[j]) +
                                  ": chamber pressures must be finite (Pa); the plant was not "
                                  "stepped");
  }
  // A command outside [0, p_max] is clamped into it by the plant: a warning says which.
  std::string clamped;
  for (int j = 0; j < nc; ++j) {
    if (pressures[j] < 0 || pressures[j] > p.p_max_pa)
      clamped += (clamped.empty() ? "" : ", ") + std::string("chamber ") + std::to_string(j) +
                 ": " + Num(pressures[j]) + " Pa -> " +
                 Num(std::clamp(pressures[j], 0.0, p.p_max_pa)) + " Pa";
  }
  if (!clamped.empty()) {
    const std::string message = "plant.step: command clamped into [0, p_max = " +
                                Num(p.p_max_pa) + " Pa] (" + clamped + ")";
    if (PyErr_WarnEx(g_clamp_warning, message.c_str(), 1) < 0) throw py::error_already_set();
  }
  StepStatus status;
  {
    py::gil_scoped_release release;
    status = p.plant->Step(dt, pressures);
  }
  return PyStatusName(status);
}

// A controller with what Python checks of each call: its arm's sizes and, for an MPC, the time
// of the last compute (an MPC's step is at a later time than the one before; the other
// controllers do not read the time).
struct PyController {
  std::unique_ptr<Controller> controller;
  int nq = 0;
  int nc = 0;
  bool needs_pressures = false;  // pressure_mpc: the measured chamber pressures are its state
  bool checks_time = false;      // an MPC: an observation not later than the last is stale
  bool have_time = false;
  double last_time_s = 0;
};

std::unique_ptr<PyController> PyWrapController(std::unique_ptr<Controller> c, const ArmModel& arm) {
  auto out = std::make_unique<PyController>();
  if (const auto* mpc = dynamic_cast<const MpcController*>(c.get())) {
    out->needs_pressures = mpc->options().pressure_states;
    out->checks_time = true;
  }
  out->controller = std::move(c);
  out->nq = arm.nq();
  out->nc = arm.num_chambers();
  return out;
}

// Raises ValueError naming what of the observation the controller cannot use (it would fall
// back, status invalid_input, without saying why).
void PyCheckObservation(const PyController& pc, const Observation& o, const std::string& call) {
  const std::string who = call + ": observation.";
  const std::string name = pc.controller->name();
  if (o.q.size() != pc.nq) {
    throw std::invalid_argument(
        who + "q has " + std::to_string(o.q.size()) + " values; " + name + "'s arm has nq = " +
        std::to_string(pc.nq) + " (rad)" +
        (o.q.size() == 0 ? ". A measurement without q_true (the Bullet plant's, a motion "
                           "capture's) gives q through an estimator: "
                           "softmpc.make_estimator(\"default\").update(measurement)"
                         : ""));
  }
  if (o.dq.size() != pc.nq)
    throw std::invalid_argument(who + "dq has " + std::to_string(o.dq.size()) + " values; " +
                                name + "'s arm has nq = " + std::to_string(pc.nq) + " (rad/s)");
  if (!o.q.allFinite()) throw std::invalid_argument(who + "q = " + Vec(o.q) + " is not finite");
  if (!o.dq.allFinite()) throw std::invalid_argument(who + "dq = " + Vec(o.dq) + " is not finite");
  if (!std::isfinite(o.time_s))
    throw std::invalid_argument(who + "time_s = " + Num(o.time_s) + " is not finite");
  const auto np = o.chamber_pressures.size();
  if (np != pc.nc && (np != 0 || pc.needs_pressures))
    throw std::invalid_argument(who + "chamber_pressures has " + std::to_string(np) + " values; " +
                                name + "'s arm has " + std::to_string(pc.nc) + " chambers (Pa)");
  if (pc.needs_pressures && !o.chamber_pressures.allFinite())
    throw std::invalid_argument(who + "chamber_pressures = " + Vec(o.chamber_pressures) +
                                " is not finite; " + name + " needs them (its state has the "
                                "chamber pressures)");
}

// The preview a controller reads: exactly preview_steps() + 1 rows (fewer or more is a caller's
// mistake the C++ loop would silently pad or ignore).
ReferencePreview PyControllerPreview(const Controller& c, const RowMatrix& points) {
  const int want = c.preview_steps() + 1;
  if (points.cols() == 3 && points.rows() != want)
    throw std::invalid_argument(
        "reference_preview: " + c.name() + " reads " + std::to_string(want) +
        " tip points (controller.preview_steps + 1 = " + std::to_string(c.preview_steps()) +
        " + 1; an MPC's horizon N + 1), got " + std::to_string(points.rows()) + " rows");
  return PyPreview(points);
}

py::tuple PyCompute(PyController& pc, const Observation& obs, const RowMatrix& preview_points,
                    bool allow_stale) {
  Controller& c = *pc.controller;
  const ReferencePreview preview = PyControllerPreview(c, preview_points);
  PyCheckObservation(pc, obs, "compute");
  const bool stale = pc.checks_time && pc.have_time && !(obs.time_s > pc.last_time_s);
  if (stale && !allow_stale)
    throw std::invalid_argument(
        "compute: observation.time_s = " + Num(obs.time_s) + " s is not after the previous "
        "compute's " + Num(pc.last_time_s) + " s: each compute() of " + c.name() +
        " is the control step at a later time (a new observation, e.g. "
        "time_s=measurement.time_s). reset() starts again; "
        "allow_stale=True passes a stale estimate on, as the runner does when its estimate is "
        "frozen (an MPC then holds its plan: status invalid_input, fallback)");
  if (!stale) {
    pc.have_time = true;
    pc.last_time_s = obs.time_s;
  }
  Command cmd;
  ControllerStats stats;
  {
    py::gil_scoped_release release;
    std::unique_lock<std::mutex> lock(PyIpoptLock(), std::defer_lock);
    if (c.solver() == "ipopt") lock.lock();
    cmd = c.Compute(obs, preview);
    stats = c.stats();
  }
  py::dict command;
  command["chamber_pressures"] = cmd.chamber_pressures;
  command["pseudo_pressures"] = cmd.pseudo_pressures;
  return py::make_tuple(command, PyStatsDict(stats));
}

void PyReset(PyController& pc, const Observation& first) {
  PyCheckObservation(pc, first, "reset");
  pc.have_time = false;
  py::gil_scoped_release release;
  pc.controller->Reset(first);
}

void PyPrepare(PyController& pc, const RowMatrix& preview_points) {
  Controller& c = *pc.controller;
  const ReferencePreview preview = PyControllerPreview(c, preview_points);
  py::gil_scoped_release release;
  std::unique_lock<std::mutex> lock(PyIpoptLock(), std::defer_lock);
  if (c.solver() == "ipopt") lock.lock();
  c.Prepare(preview);
}

std::unique_ptr<PyController> PyMakeControllerFrom(const std::string& type,
                                                   const std::string& options,
                                                   bool options_is_path, const PyArm& arm) {
  YAML::Node node;
  std::string source = "<controller options>";
  if (options_is_path) {
    const Document d = PyReadDocument(options, true, "controller options");
    node = JsonToYaml(d.json);
    source = d.source;
  } else if (!options.empty()) {
    node = JsonToYaml(PyParseJson(options));
  }
  std::unique_ptr<Controller> c;
  {
    py::gil_scoped_release release;
    c = MakeController(type, arm.model, node, source);
  }
  return PyWrapController(std::move(c), arm.model);
}

// A plant spec: {type, arm (default config/arms/sopra.yaml), options, obstacles, seed}.
std::unique_ptr<PyPlant> PyMakePlantFrom(const std::string& spec, bool is_path) {
  const Document d = PyReadDocument(spec, is_path, "plant");
  const nlohmann::json& j = d.json;
  if (!j.is_object()) throw ConfigError(d.source, "", "expected a mapping");
  for (const auto& [key, value] : j.items()) {
    static const std::vector<std::string> kKeys = {"type", "name", "arm", "options", "obstacles",
                                                   "seed", "step_s"};
    if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end())
      throw ConfigError(d.source, key, "unknown key (expected type, arm, options, obstacles, seed)");
  }
  if (!j.contains("type") || !j["type"].is_string())
    throw ConfigError(d.source, "type", "required: cvode or bullet");
  ComponentSpec plant;
  plant.type = j["type"].get<std::string>();
  plant.name = plant.type;
  if (j.contains("options") && !j["options"].is_null()) {
    if (!j["options"].is_object()) throw ConfigError(d.source, "options", "expected a mapping");
    plant.options = j["options"];
  }
  std::vector<ObstacleSpec> obstacles;
  if (j.contains("obstacles")) {
    if (!j["obstacles"].is_array()) throw ConfigError(d.source, "obstacles", "expected a list");
    for (std::size_t i = 0; i < j["obstacles"].size(); ++i) {
      const JsonReader reader(d.source);
      obstacles.push_back(
          ParseObstacle(reader, j["obstacles"][i], "obstacles[" + std::to_string(i) + "]"));
    }
  }
  std::uint64_t seed = 0;
  if (j.contains("seed")) {
    if (!j["seed"].is_number_integer() || j["seed"].get<std::int64_t>() < 0)
      throw ConfigError(d.source, "seed", "expected an integer ≥ 0");
    seed = j["seed"].get<std::uint64_t>();
  }
  std::string arm = "config/arms/sopra.yaml";
  if (j.contains("arm")) {
    if (!j["arm"].is_string()) throw ConfigError(d.source, "arm", "expected a file name");
    arm = j["arm"].get<std::string>();
  }
  const ArmModel model = PyLoadArm(arm);
  auto out = std::make_unique<PyPlant>();
  out->p_max_pa = model.p_max();
  py::gil_scoped_release release;
  std::unique_ptr<Plant> p = MakePlantFromSpec(plant, obstacles, seed, model, d.source);
  p->Reset(p->RestState(Eigen::VectorXd::Zero(model.nq()),
                        Eigen::VectorXd::Zero(model.num_chambers())));
  out->plant = std::move(p);
  return out;
}

// --- scenarios, components, runs ---------------------------------------------------------

Scenario PyLoadScenarioFile(const std::string& file, std::optional<std::uint64_t> seed) {
  Scenario s = LoadScenario(app::ResolveResource(file), app::ResolveResource);
  if (seed) s.seed = *seed;
  return s;
}

// The components of a run, each moved into its own Python object.
struct PyComponents {
  std::unique_ptr<PyPlant> plant;
  std::unique_ptr<PyController> controller;
  std::unique_ptr<Estimator> estimator;
  PlantState initial;
  Eigen::VectorXd initial_command;
  double p_max_pa = 0;
};

py::dict PySummaryDict(const SuiteRunSummary& s) {
  py::dict d;
  d["total"] = s.total;
  d["completed"] = s.completed;
  d["skipped"] = s.skipped;
  d["failed"] = s.failed;
  d["plant_failures"] = s.plant_failures;
  d["plant_failure_runs"] = s.plant_failure_runs;
  return d;
}

// --- progress of runs and suites ----------------------------------------------------------

// Control steps done and to do, in memory shared with the suite's forked workers (mapped before
// they fork): each worker's controller counts its steps, the calling process reads them.
struct StepCounters {
  std::atomic<std::int64_t> done{0};
  std::atomic<std::int64_t> total{0};
};
static_assert(std::atomic<std::int64_t>::is_always_lock_free, "counted across processes");

class SharedStepCounters {
 public:
  SharedStepCounters() {
    void* p = ::mmap(nullptr, sizeof(StepCounters), PROT_READ | PROT_WRITE,
                     MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::runtime_error("progress: cannot map shared memory");
    counters_ = new (p) StepCounters();
  }
  ~SharedStepCounters() {
    counters_->~StepCounters();
    ::munmap(counters_, sizeof(StepCounters));
  }
  SharedStepCounters(const SharedStepCounters&) = delete;
  SharedStepCounters& operator=(const SharedStepCounters&) = delete;
  StepCounters* get() const { return counters_; }

 private:
  StepCounters* counters_ = nullptr;
};

// A controller that counts its control steps (Compute calls) and otherwise is the one it wraps.
class CountingController final : public Controller {
 public:
  CountingController(std::unique_ptr<Controller> inner, std::atomic<std::int64_t>* done)
      : inner_(std::move(inner)), done_(done) {}
  void Reset(const Observation& first) override { inner_->Reset(first); }
  const Command& Compute(const Observation& now, const ReferencePreview& ref) override {
    const Command& c = inner_->Compute(now, ref);
    done_->fetch_add(1, std::memory_order_relaxed);
    return c;
  }
  void Prepare(const ReferencePreview& next) override { inner_->Prepare(next); }
  const ControllerStats& stats() const override { return inner_->stats(); }
  double period() const override { return inner_->period(); }
  int horizon() const override { return inner_->horizon(); }
  int preview_steps() const override { return inner_->preview_steps(); }
  std::string name() const override { return inner_->name(); }
  std::string solver() const override { return inner_->solver(); }

 private:
  std::unique_ptr<Controller> inner_;
  std::atomic<std::int64_t>* done_;
};

// The runs' component factory, counting: the runs (in forked workers) count their steps.
ComponentFactory CountingFactory(StepCounters* counters) {
  const ComponentFactory base = DefaultComponentFactory();
  return [base, counters](const Scenario& s) {
    RunComponents c = base(s);
    c.controller = std::make_unique<CountingController>(std::move(c.controller), &counters->done);
    return c;
  };
}

// What the suite calls with every run of its shard once they are checked (before any run
// starts): their control steps are the total (runs a resume skips included, counted as done
// at the end). Not from the factory: validation builds one run per configuration, not one per
// seed.
using RunsHook = std::function<void(const std::vector<RunSpec>&)>;

RunsHook CountingTotal(StepCounters* counters) {
  return [counters](const std::vector<RunSpec>& runs) {
    std::int64_t total = 0;
    for (const auto& r : runs) total += r.scenario.control_steps();
    counters->total.fetch_add(total);
  };
}

// Runs f(factory, on_validated) (the GIL released; f gives on_validated to the suite's
// SuiteRunOptions) so that Ctrl-C stops it between control steps: SIGINT requests a stop for the
// duration (experiments/cancellation.h), and a stopped run or suite raises KeyboardInterrupt
// here, as Python code would, instead of when the whole run has ended.
// With a progress callback, f runs on a thread of its own while this one calls
// progress(done, total) (control steps; the GIL held) whenever the count moved, at most 10 times
// a second, and once more with (total, total) when f has finished. An exception the callback
// raises stops f as Ctrl-C does and is raised here.
template <typename F>
WorkflowResult Interruptible(F&& f, const py::object& progress) {
  WorkflowResult r;
  bool stopped = false;
  std::exception_ptr error;           // f's
  std::exception_ptr callback_error;  // the progress callback's
  std::optional<SharedStepCounters> shared;
  if (!progress.is_none()) shared.emplace();
  StepCounters* counters = shared ? shared->get() : nullptr;
  std::int64_t shown = 0;  // the steps done the callback was last called with
  bool called = false;
  {
    py::gil_scoped_release release;
    ScopedSigintStop stop;
    if (!counters) {
      try {
        r = f(DefaultComponentFactory(), RunsHook());
      } catch (const Cancelled&) {
        stopped = true;
      }
    } else {
      std::mutex mutex;
      std::condition_variable finished_cv;
      bool finished = false;
      std::thread worker([&] {
        try {
          r = f(CountingFactory(counters), CountingTotal(counters));
        } catch (const Cancelled&) {
          stopped = true;
        } catch (...) {
          error = std::current_exception();
        }
        std::lock_guard<std::mutex> lock(mutex);
        finished = true;
        finished_cv.notify_all();
      });
      for (;;) {
        {
          std::unique_lock<std::mutex> lock(mutex);
          if (finished_cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return finished; }))
            break;
        }
        if (callback_error) continue;
        // The total is complete once the suite has checked its runs (on_validated).
        const std::int64_t total = counters->total.load();
        const std::int64_t done =
            std::min(counters->done.load(std::memory_order_relaxed), total);
        if (done <= shown) continue;
        shown = done;
        called = true;
        py::gil_scoped_acquire acquire;
        try {
          progress(shown, total);
        } catch (...) {
          callback_error = std::current_exception();
          RequestStop();
        }
      }
      worker.join();
    }
    stopped = stopped || StopRequested();
    ClearStop();
  }
  if (callback_error) std::rethrow_exception(callback_error);
  if (error) std::rethrow_exception(error);
  if (stopped) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  if (counters) {
    // Done: runs skipped on resume and runs that ended early count as done.
    const std::int64_t total = counters->total.load();
    if (!called || shown < total) progress(total, total);
  }
  return r;
}

py::dict PyRunScenario(const std::string& scenario, const std::string& out,
                     std::optional<std::uint64_t> seed, bool force, bool quiet, bool plots,
                     bool allow_large, const py::object& progress) {
  const WorkflowResult r = Interruptible(
      [&](const ComponentFactory& factory, const RunsHook& on_validated) {
        WorkflowOptions o;
        o.suite.quiet = quiet;
        o.suite.on_validated = on_validated;
        o.suite.limits = app::LoadAppWorkLimits(allow_large);
        o.suite.existing = force ? ExistingOutput::kOverwrite : ExistingOutput::kRefuse;
        o.report_options.plots = plots;
        return RunScenarioFile(app::ResolveResource(scenario), out, o, app::ResolveResource,
                               factory, seed ? &*seed : nullptr);
      },
      progress);
  return PySummaryDict(r.summary);
}

py::dict PyRunSuiteOf(const std::string& suite, const std::string& out, int jobs,
                    const std::string& shard, bool force, bool resume, bool quiet, bool report,
                    bool plots, bool allow_large, const py::object& progress) {
  if (force && resume) throw std::invalid_argument("--force excludes --resume");
  if (jobs < 1) throw std::invalid_argument("--jobs: must be ≥ 1");
  const WorkflowResult r = Interruptible(
      [&](const ComponentFactory& factory, const RunsHook& on_validated) {
        WorkflowOptions o;
        o.suite.jobs = jobs;
        ParseShard(shard, &o.suite.shard_index, &o.suite.shard_count);
        o.suite.quiet = quiet;
        o.suite.on_validated = on_validated;
        o.suite.limits = app::LoadAppWorkLimits(allow_large);
        o.suite.existing = force    ? ExistingOutput::kOverwrite
                           : resume ? ExistingOutput::kResume
                                    : ExistingOutput::kRefuse;
        o.report = report;
        o.report_options.plots = plots;
        return RunSuiteFile(app::ResolveResource(suite), out, o, app::ResolveResource, factory);
      },
      progress);
  py::dict d = PySummaryDict(r.summary);
  d["reported"] = r.reported;
  return d;
}

// log.csv as {column: array}, through the harness's own reader (schema checked).
py::dict PyReadLog(const std::string& file) {
  const RunLog log = ReadLogCsv(file);
  const std::vector<std::string> cols = LogColumns(log.nq, log.num_chambers);
  const std::size_t n = log.rows.size();
  std::vector<Eigen::VectorXd> numeric(cols.size(), Eigen::VectorXd(n));
  py::list status;
  for (std::size_t k = 0; k < n; ++k) {
    const LogRow& r = log.rows[k];
    std::size_t c = 0;
    numeric[c++][k] = r.time_s;
    for (int i = 0; i < 3; ++i) numeric[c++][k] = r.ref[i];
    for (int i = 0; i < 3; ++i) numeric[c++][k] = r.tip[i];
    for (int i = 0; i < log.nq; ++i) numeric[c++][k] = r.q[i];
    for (int i = 0; i < log.nq; ++i) numeric[c++][k] = r.dq[i];
    for (int i = 0; i < log.num_chambers; ++i) numeric[c++][k] = r.p_cmd[i];
    for (int i = 0; i < log.num_chambers; ++i) numeric[c++][k] = r.p_meas[i];
    numeric[c++][k] = r.solve_ms;
    status.append(r.status);
    ++c;
    numeric[c++][k] = r.fallback;
    numeric[c++][k] = r.deadline_miss;
    numeric[c++][k] = r.contacts;
  }
  py::dict d;
  for (std::size_t c = 0; c < cols.size(); ++c) {
    if (cols[c] == "status") {
      d[py::str(cols[c])] = status;
    } else {
      d[py::str(cols[c])] = numeric[c];
    }
  }
  return d;
}

int PyIdentify(const std::vector<std::string>& args) {
  py::gil_scoped_release release;
  app::CommandLine command_line;
  std::vector<std::string> argv = {"identify"};
  argv.insert(argv.end(), args.begin(), args.end());
  return command_line.Run(argv);
}

}  // namespace
}  // namespace softmpc::python

PYBIND11_MODULE(_softmpc, m) {
  using namespace softmpc;          // NOLINT: the module's one translation unit
  using namespace softmpc::python;  // NOLINT
  m.doc() = "softmpc: model predictive control of soft pneumatic continuum arms (C++ core)";
  m.attr("__version__") = SOFTMPC_VERSION;

  py::register_exception<ConfigError>(m, "ConfigError", PyExc_ValueError).doc() =
      "Bad configuration (a file, a key, a value): the message the command line prints after "
      "'softmpc: ', naming the file and key. A ValueError.";
  g_clamp_warning = PyErr_NewExceptionWithDoc(
      "softmpc.ClampWarning",
      "plant.step() clamped a command into [0, p_max]: the message names each chamber, the "
      "pressure asked for and the one applied (Pa). A UserWarning.",
      PyExc_UserWarning, nullptr);
  if (g_clamp_warning == nullptr) throw py::error_already_set();
  m.add_object("ClampWarning", py::handle(g_clamp_warning));
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const CLI::ParseError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const nlohmann::json::exception& e) {
      const std::string what =
          "unexpected JSON content (" + app::StripLibraryPrefix(e.what()) + ")";
      PyErr_SetString(PyExc_RuntimeError, what.c_str());
    }
  });

  py::class_<PyArm>(m, "ArmModel",
                    "An arm model (config/arms/*.yaml): the piecewise-constant-curvature "
                    "kinematics and dynamics the controllers and plants use. Build one with "
                    "ArmModel.load(path).")
      .def_static(
          "load",
          [](const std::string& path) {
            const std::string file = app::ResolveResource(path);
            return PyArm{ArmModel::FromYaml(file), file};
          },
          py::arg("path"),
          R"(The arm of a YAML file.

path: the file, or config/... found as the command line finds it (the path, then under
$SOFTMPC_DATA_DIR, then softmpc.DATA_DIR). Returns an ArmModel. Raises ConfigError on a
missing file or a bad key or value.)")
      .def_property_readonly("path", [](const PyArm& a) { return a.path; },
                             "The file it was loaded from (resolved).")
      .def_property_readonly("name", [](const PyArm& a) { return a.model.params().name; },
                             "The arm's name (its file's `name`).")
      .def_property_readonly("nq", [](const PyArm& a) { return a.model.nq(); },
                             "Generalised coordinates: the curvature (θx, θy) of each PCC "
                             "section, base to tip (rad).")
      .def_property_readonly("nu", [](const PyArm& a) { return a.model.nu(); },
                             "Pseudo-pressure inputs: 2 per segment (Pa).")
      .def_property_readonly("num_segments", [](const PyArm& a) { return a.model.num_segments(); },
                             "Actuated segments (3 chambers each).")
      .def_property_readonly("num_sections", [](const PyArm& a) { return a.model.num_sections(); },
                             "PCC sections of the model (nq / 2).")
      .def_property_readonly("num_chambers", [](const PyArm& a) { return a.model.num_chambers(); },
                             "Pressure chambers: 3 per segment.")
      .def_property_readonly("p_max", [](const PyArm& a) { return a.model.p_max(); },
                             "The chamber pressure limit (Pa): chambers work in [0, p_max].")
      .def(
          "at",
          [](const PyArm& a, const Eigen::VectorXd& q, const std::optional<Eigen::VectorXd>& dq,
             std::optional<double> ts, bool pressure_states) {
            return PyModelAt(a.model, a.path, q, dq, ts ? *ts : kInspectionDefaultTs_s,
                             pressure_states);
          },
          py::arg("q"), py::arg("dq") = py::none(), py::arg("ts") = py::none(),
          py::arg("pressure_states") = false,
          R"(The model at a state, as `softmpc model --json` prints it (identical numbers).

q: curvatures (nq, rad); dq: their rates (nq, rad/s; None: zero); ts: the discretisation
period (s; None: 1/15 s, the command's default); pressure_states: the linearisation with the
chamber pressures in the state (pressure_mpc's). Returns a dict: arm, units, q, dq, ts, tip (m),
frames (list of {position (m), rotation}), tip_jacobian, B, c, g, K, D, A, Ad, Bd, wd. Raises
ValueError on a q or dq of the wrong size.)")
      .def("__repr__", [](const PyArm& a) {
        return "ArmModel(" + Quoted(a.model.params().name) + ", path=" + Quoted(a.path) +
               ", num_segments=" + std::to_string(a.model.num_segments()) +
               ", nq=" + std::to_string(a.model.nq()) +
               ", num_chambers=" + std::to_string(a.model.num_chambers()) +
               ", p_max=" + Num(a.model.p_max()) + " Pa)";
      });

  py::class_<PlantState>(m, "PlantState",
                         "A plant's full state (plant.state()), opaque: plant.reset(state) "
                         "restores it and the plant continues exactly as from there.")
      .def_readonly("plant", &PlantState::plant, "The plant type that wrote it.")
      .def_readonly("time_s", &PlantState::time_s, "The plant's time (s).")
      .def_readonly("values", &PlantState::values,
                    "The state vector, in the plant's own layout (plants/*.h).")
      .def("__repr__", [](const PlantState& s) {
        return "PlantState(plant=" + Quoted(s.plant) + ", time_s=" + Num(s.time_s) + ", " +
               std::to_string(s.values.size()) + " values)";
      });

  py::class_<Measurement>(m, "Measurement",
                          "What a plant's sensors give (plant.measure()), or a measurement of "
                          "your own for an estimator: motion-capture frames and chamber "
                          "pressures at a time.")
      .def(py::init([](const std::vector<RowMatrix>& frames, const Eigen::VectorXd& pressures,
                       double time_s, const std::optional<Eigen::VectorXd>& q_true,
                       const std::optional<Eigen::VectorXd>& dq_true) {
             Measurement x;
             x.time_s = time_s;
             for (std::size_t i = 0; i < frames.size(); ++i) {
               if (frames[i].rows() != 4 || frames[i].cols() != 4)
                 throw std::invalid_argument("frames[" + std::to_string(i) +
                                             "]: expected a 4 x 4 homogeneous transform");
               Eigen::Isometry3d f = Eigen::Isometry3d::Identity();
               f.matrix() = frames[i];
               x.frames.push_back(f);
             }
             x.chamber_pressures = pressures;
             if (q_true) x.q_true = *q_true;
             if (dq_true) x.dq_true = *dq_true;
             return x;
           }),
           py::arg("frames"), py::arg("chamber_pressures"), py::arg("time_s") = 0.0,
           py::arg("q_true") = py::none(), py::arg("dq_true") = py::none(),
           R"(A measurement of your own.

frames: 4 x 4 world poses (m), base first, tip last (one per segment end, as plant.measure()
gives them); chamber_pressures: measured, 3 per segment (Pa); time_s: when it was taken (s);
q_true, dq_true: the true curvature state if you know it (rad, rad/s; for the truth estimator
and logs). Raises ValueError on a frame that is not 4 x 4.)")
      .def_readonly("time_s", &Measurement::time_s, "When it was taken (s).")
      .def_property_readonly(
          "tip", [](const Measurement& x) { return Eigen::VectorXd(MeasuredTip(x)); },
          "The tip frame's position (world, m); NaN when there are no frames.")
      .def_readonly("chamber_pressures", &Measurement::chamber_pressures,
                    "Measured chamber pressures, 3 per segment (Pa).")
      .def_readonly("q_true", &Measurement::q_true,
                    "The true curvature q (rad) where the plant has it (cvode); empty on the "
                    "Bullet plant and a motion capture's: estimate q with make_estimator().")
      .def_readonly("dq_true", &Measurement::dq_true,
                    "The true curvature rates (rad/s) where the plant has them (cvode); empty "
                    "otherwise.")
      .def_property_readonly(
          "frames",
          [](const Measurement& x) {
            std::vector<RowMatrix> frames;
            for (const auto& f : x.frames) frames.push_back(f.matrix());
            return frames;
          },
          "The measured 4 x 4 world poses (m), base first, tip last.")
      .def("to_dict", &PyMeasurementDict,
           "The measurement as a dict: time_s, frames, chamber_pressures, q_true, dq_true, tip.")
      .def("__repr__", [](const Measurement& x) {
        return "Measurement(time_s=" + Num(x.time_s) + ", tip=" +
               Vec(Eigen::VectorXd(MeasuredTip(x))) + " m, chamber_pressures=" +
               Vec(x.chamber_pressures) + " Pa, " + std::to_string(x.frames.size()) +
               " frames, q_true=" + (x.q_true.size() ? Vec(x.q_true) + " rad" : "none") + ")";
      });

  py::class_<Observation>(m, "Observation",
                          "What a controller sees at a control step: the estimated curvature "
                          "state, the measured chamber pressures and tip, and the time. An "
                          "estimator's update() gives one; or build it yourself.")
      .def(py::init([](const Eigen::VectorXd& q, const std::optional<Eigen::VectorXd>& dq,
                       const Eigen::VectorXd& chamber_pressures,
                       const std::optional<Eigen::VectorXd>& tip, double time_s) {
             if (q.size() == 0)
               throw std::invalid_argument(
                   "Observation: q is empty; a controller needs the curvature q (rad). A "
                   "measurement without q_true (the Bullet plant's, a motion capture's) gives q "
                   "through an estimator: softmpc.make_estimator(\"default\").update(measurement)");
             if (dq && dq->size() != q.size())
               throw std::invalid_argument("Observation: dq has " + std::to_string(dq->size()) +
                                           " values, q " + std::to_string(q.size()));
             Observation o;
             o.q = q;
             o.dq = dq ? *dq : Eigen::VectorXd::Zero(q.size());
             o.chamber_pressures = chamber_pressures;
             o.tip = PyTip3(tip);
             o.time_s = time_s;
             return o;
           }),
           py::arg("q"), py::arg("dq") = py::none(), py::arg("chamber_pressures"),
           py::arg("tip") = py::none(), py::arg("time_s") = 0.0,
           R"(An observation of your own.

q: curvatures (nq, rad; not empty); dq: their rates (rad/s; None: zero); chamber_pressures:
measured, 3 per segment (Pa); tip: the measured tip position (world, m; None: NaN, not
measured); time_s: its time (s), later at every compute(). Raises ValueError on an empty q or a
dq of another size.)")
      .def_readwrite("time_s", &Observation::time_s,
                     "Its time (s); later at each compute() of an MPC.")
      .def_readwrite("q", &Observation::q, "The estimated curvatures (rad).")
      .def_readwrite("dq", &Observation::dq, "The estimated curvature rates (rad/s).")
      .def_readwrite("chamber_pressures", &Observation::chamber_pressures,
                     "Measured chamber pressures, 3 per segment (Pa).")
      .def_property(
          "tip", [](const Observation& o) { return Eigen::VectorXd(o.tip); },
          [](Observation& o, const std::optional<Eigen::VectorXd>& t) { o.tip = PyTip3(t); },
          "The measured tip position (world, m); NaN when none is measured.")
      .def("__repr__", [](const Observation& o) {
        return "Observation(time_s=" + Num(o.time_s) + ", q=" + Vec(o.q) + " rad, dq=" +
               Vec(o.dq) + " rad/s, chamber_pressures=" + Vec(o.chamber_pressures) +
               " Pa, tip=" + Vec(Eigen::VectorXd(o.tip)) + " m)";
      });

  py::class_<PyPlant>(m, "Plant",
                      "A simulated arm (make_plant(), components()): hold chamber pressures "
                      "for a time with step(), read its sensors with measure(); its state "
                      "saves and restores exactly.")
      .def("rest_state",
           [](const PyPlant& p, const Eigen::VectorXd& q, const Eigen::VectorXd& pressures) {
             return p.plant->RestState(q, pressures);
           },
           py::arg("q"), py::arg("chamber_pressures"),
           R"(The state at rest at curvature q (rad) with the chamber_pressures (Pa, 3 per
segment) held, for reset(). Returns a PlantState; raises ValueError on wrong sizes or non-finite
values.)")
      .def("reset", [](PyPlant& p, const PlantState& s) { p.plant->Reset(s); }, py::arg("state"),
           py::call_guard<py::gil_scoped_release>(),
           "Restores `state`, a PlantState from state() or rest_state(): the plant continues "
           "exactly as from there. Raises ValueError on another plant type's state.")
      .def("state", [](const PyPlant& p) { return p.plant->state(); },
           "The plant's full state now, a PlantState for reset().")
      .def("step", &PyStep, py::arg("pressures"), py::arg("dt"),
           R"(Holds the chamber pressures for dt and integrates.

pressures: the commanded chamber pressures, 3 per segment (Pa); dt: how long (s, > 0). A
command outside [0, p_max] is clamped into it, with a softmpc.ClampWarning naming the chambers.
Returns the status: "ok" or "integrator_failure". Raises ValueError on a wrong number of
pressures, a non-finite one (the plant is not stepped) or dt <= 0.)")
      .def("measure", [](PyPlant& p) { return p.plant->Measure(); },
           "What the sensors give now, a Measurement (with sensor noise if configured).")
      .def("set_tip_force", [](PyPlant& p, const Eigen::Vector3d& f) { return p.plant->SetTipForce(f); },
           py::arg("force"),
           "An external force on the tip (world frame, N), held until changed. Returns False "
           "(and does nothing) on a plant without this input.")
      .def_property_readonly("time", [](const PyPlant& p) { return p.plant->time(); },
                             "The plant's time (s).")
      .def_property_readonly("num_segments", [](const PyPlant& p) { return p.plant->num_segments(); },
                             "Actuated segments (3 chambers each).")
      .def_property_readonly("p_max", [](const PyPlant& p) { return p.p_max_pa; },
                             "The chamber pressure limit commands are clamped to (Pa).")
      .def_property_readonly("num_contacts",
                             [](const PyPlant& p) { return p.plant->contacts().size(); },
                             "Contacts of the last step (0 on plants without collision geometry).")
      .def_property_readonly("name", [](const PyPlant& p) { return p.plant->name(); },
                             "The plant type (cvode, bullet, ...).")
      .def("__repr__", [](const PyPlant& p) {
        return "Plant(" + Quoted(p.plant->name()) + ", time=" + Num(p.plant->time()) +
               " s, num_segments=" + std::to_string(p.plant->num_segments()) +
               ", p_max=" + Num(p.p_max_pa) + " Pa)";
      });

  py::class_<Estimator>(m, "Estimator",
                        "A state estimator (make_estimator(), components()): measurements in, "
                        "observations out.")
      .def("reset", &Estimator::Reset, py::arg("first"),
           "Starts again at the Measurement `first`.")
      .def("update", [](Estimator& e, const Measurement& x) { return e.Update(x); },
           py::arg("measurement"), py::call_guard<py::gil_scoped_release>(),
           "The Observation of `measurement`, a Measurement (after reset() with the first).")
      .def_property_readonly("name", &Estimator::name,
                             "Its name (state_estimator for the default type, truth).")
      .def("__repr__", [](const Estimator& e) { return "Estimator(" + Quoted(e.name()) + ")"; });

  py::class_<PyController>(m, "Controller",
                           "A controller (make_controller(), components()): reset() with the "
                           "first observation, then compute() once per control step.")
      .def("reset", &PyReset, py::arg("first"),
           "Starts again at the Observation `first` (holding its chamber pressures). Raises "
           "ValueError on an observation of the wrong sizes.")
      .def("compute", &PyCompute, py::arg("observation"), py::arg("reference_preview"),
           py::arg("allow_stale") = false,
           R"(One control step: the command for an observation.

observation: an Observation; for an MPC at a later time_s than the previous compute's (after
reset(), any); reference_preview: the tip reference r(t + jT), j = 0 ... preview_steps, as a
(preview_steps + 1) x 3 array (m; softmpc.preview()); allow_stale: pass an observation that is
not later on (a frozen estimate, as the runner does: an MPC holds its plan, status
invalid_input). Returns (command, stats): command has chamber_pressures (3 per segment) and
pseudo_pressures (2 per segment, Pa); stats has status, iterations, solve_time_s, fallback, ...
Raises ValueError on a preview of another row count or not finite, an observation of the
wrong sizes, not finite, or not later (naming which).)")
      .def("prepare", &PyPrepare, py::arg("next_reference_preview"),
           R"(Between steps (after the command is sent, before the next measurement): the work
of the next compute() that needs no measurement (rti's preparation phase). Optional.
next_reference_preview: the next step's preview, as for compute() (m).)")
      .def("stats", [](const PyController& c) { return PyStatsDict(c.controller->stats()); },
           "The last compute()'s statistics (a dict, as compute() returns).")
      .def_property_readonly("period", [](const PyController& c) { return c.controller->period(); },
                             "Its control period T (s).")
      .def_property_readonly("horizon", [](const PyController& c) { return c.controller->horizon(); },
                             "Its prediction horizon N in steps (0 without one).")
      .def_property_readonly(
          "preview_steps", [](const PyController& c) { return c.controller->preview_steps(); },
          "The reference preview it reads: preview_steps + 1 tip points (an MPC's horizon; 2 "
          "for osc and inverse_dynamics; 0 for quasi_static and curvature_pid).")
      .def_property_readonly("name", [](const PyController& c) { return c.controller->name(); },
                             "Its type (robust_mpc, osc, ...).")
      .def_property_readonly("solver", [](const PyController& c) { return c.controller->solver(); },
                             "Its optimisation back-end (ipopt, rti, sqp) or none.")
      .def("__repr__", [](const PyController& c) {
        const Controller& k = *c.controller;
        return "Controller(" + Quoted(k.name()) + ", solver=" + Quoted(k.solver()) +
               ", period=" + Num(k.period()) + " s, horizon=" + std::to_string(k.horizon()) +
               ", preview_steps=" + std::to_string(k.preview_steps()) + ")";
      });

  m.def(
      "_make_estimator",
      [](const std::string& type, const std::string& options, const PyArm& arm) {
        ComponentSpec spec{type, type, options.empty() ? nlohmann::json::object()
                                                       : PyParseJson(options)};
        return MakeEstimatorFromSpec(spec, true, arm.model, "<estimator>");
      },
      py::arg("type"), py::arg("options"), py::arg("arm"));
  m.def("_make_plant", &PyMakePlantFrom, py::arg("spec"), py::arg("is_path"));
  m.def("_make_controller", &PyMakeControllerFrom, py::arg("type"), py::arg("options"),
        py::arg("options_is_path"), py::arg("arm"));
  m.def("controller_types", &ControllerTypes,
        "The controller types make_controller() and scenarios know (a list of str).");

  py::class_<Scenario>(m, "Scenario",
                       "A validated scenario (load_scenario()): the plant, controller, "
                       "estimator, reference and timing of one run.")
      .def_static("load", &PyLoadScenarioFile, py::arg("path"), py::arg("seed") = py::none(),
                  "The scenario of the YAML file `path` (config/... found as the command line "
                  "finds it), with `seed` (an int) instead of its own if given. Raises "
                  "ConfigError naming the file, key and why.")
      .def_readonly("name", &Scenario::name, "Its name (its runs' ids start with it).")
      .def_readonly("source", &Scenario::source, "The file it came from.")
      .def_readonly("arm_file", &Scenario::arm_file, "Its arm's file (resolved).")
      .def_readonly("seed", &Scenario::seed, "The run's seed (sensor noise, faults).")
      .def_readonly("duration_s", &Scenario::duration_s, "How long it runs (s).")
      .def_readonly("plant_step_s", &Scenario::plant_step_s,
                    "The longest plant integration step (s).")
      .def_property_readonly("control_period_s", &Scenario::control_period_s,
                             "The control period T (s).")
      .def_property_readonly("control_steps", &Scenario::control_steps,
                             "Control steps: round(duration_s / T), at least 1.")
      .def_property_readonly("delay_model",
                             [](const Scenario& s) { return std::string(DelayModelName(s.delay.model)); },
                             "How computation delay is modelled (none, fixed, measured).")
      .def_property_readonly("has_faults", [](const Scenario& s) { return !s.faults.empty(); },
                             "Whether it injects faults.")
      .def("reference", [](const Scenario& s, double t) { return Eigen::VectorXd(Reference(s.reference).At(t)); },
           py::arg("t"), "The tip reference at time t (s): a point (world, m).")
      .def("to_dict", [](const Scenario& s) { return PyToPython(ScenarioToJson(s)); },
           "The resolved scenario as a dict of the scenario schema (runs as the file does).")
      .def("__repr__", [](const Scenario& s) {
        return "Scenario(" + Quoted(s.name) + ", controller=" + Quoted(s.controller.type) +
               ", plant=" + Quoted(s.plant.type) + ", duration_s=" + Num(s.duration_s) +
               ", control_period_s=" + Num(s.control_period_s()) +
               ", control_steps=" + std::to_string(s.control_steps()) +
               ", seed=" + std::to_string(s.seed) + ", source=" + Quoted(s.source) + ")";
      });

  py::class_<PyComponents>(m, "Components", "The components of a run (internal: components()).")
      .def_property_readonly("initial_state", [](const PyComponents& c) { return c.initial; })
      .def_readonly("initial_command", &PyComponents::initial_command)
      .def_readonly("p_max_pa", &PyComponents::p_max_pa)
      .def("take_plant", [](PyComponents& c) { return std::move(c.plant); })
      .def("take_controller", [](PyComponents& c) { return std::move(c.controller); })
      .def("take_estimator", [](PyComponents& c) { return std::move(c.estimator); });
  m.def(
      "_components",
      [](const Scenario& s) {
        RunComponents rc;
        std::optional<ArmModel> arm;
        {
          py::gil_scoped_release release;
          rc = DefaultComponentFactory()(s);
          arm.emplace(ArmModel::FromYaml(s.arm_file));
        }
        auto c = std::make_unique<PyComponents>();
        c->plant = std::make_unique<PyPlant>();
        c->plant->plant = std::move(rc.plant);
        c->plant->p_max_pa = rc.p_max_pa;
        c->controller = PyWrapController(std::move(rc.controller), *arm);
        c->estimator = std::move(rc.estimator);
        c->initial = rc.initial;
        c->initial_command = rc.initial_command;
        c->p_max_pa = rc.p_max_pa;
        return c;
      },
      py::arg("scenario"));

  m.def("_run", &PyRunScenario, py::arg("scenario"), py::arg("out"), py::arg("seed"),
        py::arg("force"), py::arg("quiet"), py::arg("plots"), py::arg("allow_large"),
        py::arg("progress"));
  m.def("_suite", &PyRunSuiteOf, py::arg("suite"), py::arg("out"), py::arg("jobs"),
        py::arg("shard"), py::arg("force"), py::arg("resume"), py::arg("quiet"),
        py::arg("report"), py::arg("plots"), py::arg("allow_large"), py::arg("progress"));
  m.def("_read_log", &PyReadLog, py::arg("file"));
  m.def("_identify", &PyIdentify, py::arg("args"));
}
