#include "experiments/reference.h"

#include <fmt/core.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <stdexcept>

namespace softmpc {

const char* ReferenceTypeName(ReferenceType type) {
  switch (type) {
    case ReferenceType::kCircle:
      return "circle";
    case ReferenceType::kSquare:
      return "square";
    case ReferenceType::kFigure8:
      return "figure8";
    case ReferenceType::kSteps:
      return "steps";
    case ReferenceType::kHold:
      return "hold";
    case ReferenceType::kRecorded:
      return "recorded";
  }
  return "?";
}

namespace {

// The CSV conventions of identification/log.cc's ReadLog (which experiments/ does not link for
// this): fields split at commas and trimmed of blanks, numbers read with from_chars.
std::string TrimCell(const std::string& s) {
  const std::size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

std::vector<std::string> SplitCells(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t from = 0;
  for (;;) {
    const std::size_t comma = line.find(',', from);
    cells.push_back(TrimCell(line.substr(from, comma == std::string::npos ? comma : comma - from)));
    if (comma == std::string::npos) return cells;
    from = comma + 1;
  }
}

// A finite number filling the whole cell.
bool ParseCell(const std::string& cell, double* value) {
  const char* begin = cell.data();
  const char* end = cell.data() + cell.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, *value);
  return !cell.empty() && ec == std::errc() && ptr == end && std::isfinite(*value);
}

}  // namespace

std::shared_ptr<const RecordedTable> ReadRecordedReference(
    const std::string& file, const std::string& time_column,
    const std::vector<std::string>& columns) {
  auto fail = [&](int line, const std::string& why) -> void {
    throw std::runtime_error(line > 0 ? fmt::format("{}:{}: {}", file, line, why)
                                      : fmt::format("{}: {}", file, why));
  };
  if (columns.size() != 3)
    fail(0, fmt::format("expected three position columns, got {}", columns.size()));
  std::vector<std::string> wanted{time_column};
  wanted.insert(wanted.end(), columns.begin(), columns.end());
  std::string wanted_list;
  for (const auto& w : wanted) wanted_list += (wanted_list.empty() ? "'" : ", '") + w + "'";

  std::ifstream in(file, std::ios::binary);
  if (!in) fail(0, "cannot open the file");
  std::string line;
  int line_no = 1;
  if (!std::getline(in, line) || TrimCell(line).empty())
    fail(1, fmt::format("expected a header line naming the columns {}, found an empty file",
                        wanted_list));
  const std::vector<std::string> header = SplitCells(line);
  std::string header_list;
  for (const auto& h : header) header_list += (header_list.empty() ? "" : ", ") + h;
  std::vector<std::size_t> at;  // header index of the time column, then x, y, z
  for (const auto& w : wanted) {
    const auto it = std::find(header.begin(), header.end(), w);
    if (it == header.end())
      fail(1, fmt::format("column '{}': no such column (the header has: {})", w, header_list));
    at.push_back(static_cast<std::size_t>(it - header.begin()));
  }

  auto table = std::make_shared<RecordedTable>();
  int first_row_line = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (TrimCell(line).empty()) continue;
    const std::vector<std::string> cells = SplitCells(line);
    if (cells.size() != header.size()) {
      const std::string where =
          cells.size() < header.size()
              ? fmt::format("column '{}' and after missing", header[cells.size()])
              : fmt::format("extra fields after column '{}'", header.back());
      fail(line_no, fmt::format("expected {} comma-separated fields as in the header, found {} "
                                "({})",
                                header.size(), cells.size(), where));
    }
    double v[4];
    for (std::size_t i = 0; i < 4; ++i) {
      if (!ParseCell(cells[at[i]], &v[i]))
        fail(line_no, fmt::format("column '{}': expected a finite number, found '{}'",
                                  header[at[i]], cells[at[i]]));
    }
    if (!table->time_s.empty() && !(v[0] > table->time_s.back()))
      fail(line_no, fmt::format("column '{}': expected the time to increase, found {} after {}",
                                time_column, v[0], table->time_s.back()));
    if (table->time_s.empty()) first_row_line = line_no;
    table->time_s.push_back(v[0]);
    table->points_m.emplace_back(v[1], v[2], v[3]);
  }
  if (table->time_s.size() < 2) {
    fail(table->time_s.empty() ? 1 : first_row_line,
         fmt::format("expected at least two rows of the columns {}, found {}", wanted_list,
                     table->time_s.size()));
  }
  return table;
}

Reference::Reference(ReferenceSpec spec) : spec_(std::move(spec)) {}

double Reference::Phase(double t) const {
  if (spec_.period_s <= 0) return 0;
  const double laps = (t - spec_.start_s) / spec_.period_s;
  return std::clamp(laps, 0.0, spec_.turns);
}

double Reference::EndTime() const {
  switch (spec_.type) {
    case ReferenceType::kCircle:
    case ReferenceType::kSquare:
    case ReferenceType::kFigure8:
      return spec_.start_s + spec_.turns * spec_.period_s;
    case ReferenceType::kSteps:
      return spec_.start_s + spec_.hold_s * static_cast<double>(spec_.points.size());
    case ReferenceType::kHold:
      return spec_.start_s;
    case ReferenceType::kRecorded:
      return spec_.table ? spec_.table->time_s.back() : 0;
  }
  return 0;
}

namespace {

// Point of the square perimeter at fraction s ∈ [0, 1) of a lap, counter-clockwise, starting at
// the middle of the +x edge. Local 2-D coordinates (centre at the origin).
Eigen::Vector2d SquarePoint(double a, double s) {
  const double h = a / 2;
  double d = (s - std::floor(s)) * 4 * a;  // distance travelled from the start
  // Walk: up the +x edge (h from the middle to the corner), then the other edges.
  const Eigen::Vector2d corners[4] = {{h, h}, {-h, h}, {-h, -h}, {h, -h}};
  const Eigen::Vector2d dirs[4] = {{0, 1}, {-1, 0}, {0, -1}, {1, 0}};
  Eigen::Vector2d p(h, 0);
  // first half edge
  if (d <= h) return p + d * dirs[0];
  d -= h;
  p = corners[0];
  for (int e = 1; e < 4; ++e) {
    if (d <= a) return p + d * dirs[e];
    d -= a;
    p = corners[e];
  }
  return p + d * dirs[0];  // last half edge back to the start
}

}  // namespace

Eigen::Vector3d Reference::At(double t) const {
  const ReferenceSpec& s = spec_;
  const double sign = s.clockwise ? -1.0 : 1.0;
  switch (s.type) {
    case ReferenceType::kCircle: {
      const double phi =
          s.start_angle_deg * std::numbers::pi / 180 + sign * 2 * std::numbers::pi * Phase(t);
      return s.centre_m +
             Eigen::Vector3d(s.radius_m * std::cos(phi), s.radius_m * std::sin(phi), 0);
    }
    case ReferenceType::kSquare: {
      Eigen::Vector2d p = SquarePoint(s.side_m, Phase(t));
      const double laps = Phase(t);
      if (laps >= s.turns && std::fabs(laps - std::round(laps)) < 1e-12) p = {s.side_m / 2, 0};
      return s.centre_m + Eigen::Vector3d(p.x(), sign * p.y(), 0);
    }
    case ReferenceType::kFigure8: {
      const double phi = 2 * std::numbers::pi * Phase(t);
      return s.centre_m + Eigen::Vector3d(s.width_m / 2 * std::sin(phi),
                                          sign * s.height_m / 2 * std::sin(2 * phi), 0);
    }
    case ReferenceType::kSteps: {
      if (s.points.empty()) return Eigen::Vector3d::Zero();
      if (t < s.start_s) return s.points.front();
      const auto i = static_cast<std::size_t>(std::floor((t - s.start_s) / s.hold_s));
      return s.points[std::min(i, s.points.size() - 1)];
    }
    case ReferenceType::kHold:
      return s.point;
    case ReferenceType::kRecorded: {
      if (!s.table) return Eigen::Vector3d::Constant(NAN);
      const std::vector<double>& time = s.table->time_s;
      const std::vector<Eigen::Vector3d>& p = s.table->points_m;
      if (!(t > time.front())) return p.front();  // NaN t too
      if (t >= time.back()) return p.back();
      // The row interval [time[i], time[i + 1]) holding t.
      const std::size_t i =
          static_cast<std::size_t>(std::upper_bound(time.begin(), time.end(), t) - time.begin()) -
          1;
      const double w = (t - time[i]) / (time[i + 1] - time[i]);
      return p[i] + w * (p[i + 1] - p[i]);
    }
  }
  return Eigen::Vector3d::Zero();
}

std::vector<CornerPassage> Reference::Corners() const {
  std::vector<CornerPassage> out;
  if (spec_.type != ReferenceType::kSquare || spec_.period_s <= 0) return out;
  const double h = spec_.side_m / 2;
  const double sign = spec_.clockwise ? -1.0 : 1.0;
  const Eigen::Vector2d corners[4] = {{h, h}, {-h, h}, {-h, -h}, {h, -h}};
  const Eigen::Vector2d dirs[4] = {{0, 1}, {-1, 0}, {0, -1}, {1, 0}};  // edge e leaves corner e-1
  const double edge_time = spec_.period_s / 4;
  // Corner c (0..3) is reached after (c + 0.5) edges of a lap.
  for (int lap = 0; lap < static_cast<int>(std::ceil(spec_.turns)); ++lap) {
    for (int c = 0; c < 4; ++c) {
      const double laps = lap + (c + 0.5) / 4;
      if (laps > spec_.turns + 1e-12) break;
      CornerPassage p;
      p.point = spec_.centre_m + Eigen::Vector3d(corners[c].x(), sign * corners[c].y(), 0);
      p.incoming = Eigen::Vector3d(dirs[c].x(), sign * dirs[c].y(), 0);
      p.outgoing = Eigen::Vector3d(dirs[(c + 1) % 4].x(), sign * dirs[(c + 1) % 4].y(), 0);
      p.time_s = spec_.start_s + laps * spec_.period_s;
      p.edge_time_s = edge_time;
      out.push_back(p);
    }
  }
  return out;
}

}  // namespace softmpc
