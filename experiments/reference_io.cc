// A scenario's `reference` as data: ParseReference reads and checks the mapping (circle,
// square, figure8, steps, hold, recorded), ReferenceToJson writes it back; Vec writes a point.
#include <filesystem>
#include <set>
#include <stdexcept>
#include <string>

#include "common/json_reader.h"
#include "experiments/scenario_internal.h"

namespace softmpc {

using nlohmann::json;

namespace scenario_internal {

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

ReferenceSpec ParseReference(const JsonReader& r, const json& node, const std::string& path,
                             const std::string& source, const PathResolver& resolve,
                             bool check_files) {
  if (!node.is_object()) r.Fail(path, "expected a mapping");
  ReferenceSpec s;
  const std::string type = r.Choice(r.Require(node, path, "type"), r.Join(path, "type"),
                                    {"circle", "square", "figure8", "steps", "hold", "recorded"});
  auto key = [&](const std::string& k) { return r.Join(path, k); };
  auto req = [&](const std::string& k) -> const json& { return r.Require(node, path, k); };
  if (type == "recorded") {
    // The file is found like the scenario's arm file and recorded absolute; its rows are read
    // here, once, and shared by every copy of the spec.
    s.type = ReferenceType::kRecorded;
    r.CheckKeys(node, path, {"type", "file", "time_column", "columns"});
    const std::string given = r.String(req("file"), key("file"));
    if (given.empty()) r.Fail(key("file"), "must not be empty");
    s.time_column = r.String(req("time_column"), key("time_column"));
    if (s.time_column.empty()) r.Fail(key("time_column"), "must not be empty");
    const json& cols = req("columns");
    if (!cols.is_array() || cols.size() != 3)
      r.Fail(key("columns"), "expected three column names [x, y, z]");
    for (std::size_t i = 0; i < cols.size(); ++i) {
      s.columns.push_back(r.String(cols[i], r.Index(key("columns"), i)));
      if (s.columns.back().empty()) r.Fail(r.Index(key("columns"), i), "must not be empty");
    }
    s.file = ResolvePath(given, source, resolve);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(s.file, ec)) {
      if (check_files) r.Fail(key("file"), NotFound("reference file", given, source));
      return s;  // no rows: a report reading the metadata of a run whose file is gone
    }
    try {
      s.table = ReadRecordedReference(s.file, s.time_column, s.columns);
    } catch (const std::runtime_error& e) {
      r.Fail(key("file"), e.what());
    }
    return s;
  }
  auto common_path_keys = [&]() {
    s.centre_m = r.Vector3(req("centre_m"), key("centre_m"));
    s.period_s = r.Positive(req("period_s"), key("period_s"));
    if (r.Has(node, "turns")) s.turns = r.Positive(node.at("turns"), key("turns"));
  };
  std::set<std::string> keys{"type", "clockwise", "start_s"};
  if (type == "circle") {
    s.type = ReferenceType::kCircle;
    keys.insert({"centre_m", "radius_m", "period_s", "turns", "start_angle_deg"});
    r.CheckKeys(node, path, keys);
    common_path_keys();
    s.radius_m = r.Positive(req("radius_m"), key("radius_m"));
    if (r.Has(node, "start_angle_deg"))
      s.start_angle_deg = r.Number(node.at("start_angle_deg"), key("start_angle_deg"));
  } else if (type == "square") {
    s.type = ReferenceType::kSquare;
    keys.insert({"centre_m", "side_m", "period_s", "turns"});
    r.CheckKeys(node, path, keys);
    common_path_keys();
    s.side_m = r.Positive(req("side_m"), key("side_m"));
  } else if (type == "figure8") {
    s.type = ReferenceType::kFigure8;
    keys.insert({"centre_m", "width_m", "height_m", "period_s", "turns"});
    r.CheckKeys(node, path, keys);
    common_path_keys();
    s.width_m = r.Positive(req("width_m"), key("width_m"));
    s.height_m = r.Positive(req("height_m"), key("height_m"));
  } else if (type == "steps") {
    s.type = ReferenceType::kSteps;
    keys.insert({"points", "hold_s"});
    r.CheckKeys(node, path, keys);
    const json& pts = req("points");
    if (!pts.is_array() || pts.empty())
      r.Fail(key("points"), "expected a non-empty list of [x, y, z]");
    for (std::size_t i = 0; i < pts.size(); ++i)
      s.points.push_back(r.Vector3(pts[i], r.Index(key("points"), i)));
    s.hold_s = r.Positive(req("hold_s"), key("hold_s"));
  } else {
    s.type = ReferenceType::kHold;
    keys.insert({"point"});
    r.CheckKeys(node, path, keys);
    s.point = r.Vector3(req("point"), key("point"));
  }
  if (r.Has(node, "clockwise")) s.clockwise = r.Bool(node.at("clockwise"), key("clockwise"));
  if (r.Has(node, "start_s")) s.start_s = r.NonNegative(node.at("start_s"), key("start_s"));
  return s;
}

json ReferenceToJson(const ReferenceSpec& s) {
  json j{{"type", ReferenceTypeName(s.type)}};
  if (s.type == ReferenceType::kRecorded) {  // no start_s or clockwise: the file has the times
    j["file"] = s.file;
    j["time_column"] = s.time_column;
    j["columns"] = s.columns;
    return j;
  }
  // The closed paths share their centre, period and turns.
  auto closed_path = [&]() {
    j["centre_m"] = Vec(s.centre_m);
    j["period_s"] = s.period_s;
    j["turns"] = s.turns;
  };
  switch (s.type) {
    case ReferenceType::kCircle:
      closed_path();
      j["radius_m"] = s.radius_m;
      j["start_angle_deg"] = s.start_angle_deg;
      break;
    case ReferenceType::kSquare:
      closed_path();
      j["side_m"] = s.side_m;
      break;
    case ReferenceType::kFigure8:
      closed_path();
      j["width_m"] = s.width_m;
      j["height_m"] = s.height_m;
      break;
    case ReferenceType::kSteps: {
      json pts = json::array();
      for (const auto& p : s.points) pts.push_back(Vec(p));
      j["points"] = pts;
      j["hold_s"] = s.hold_s;
      break;
    }
    case ReferenceType::kHold:
      j["point"] = Vec(s.point);
      break;
    case ReferenceType::kRecorded:
      break;  // written above
  }
  j["clockwise"] = s.clockwise;
  j["start_s"] = s.start_s;
  return j;
}

}  // namespace scenario_internal

}  // namespace softmpc
