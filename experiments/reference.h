// Tip references r(t) in the world frame (m): circle, square, figure-8, steps, hold, recorded.
//
// Periodic paths (circle, square, figure-8) lie in the horizontal plane z = centre.z; they hold
// their start point until `start_s`, run `turns` laps of `period_s` each, then hold their end
// point. Conventions (all counter-clockwise seen from above unless `clockwise`):
//   circle    r = c + R (cos φ, sin φ, 0), φ = φ0 + 2π (t − start)/period
//   square    side a, constant speed along the perimeter, starting at the middle of the +x
//             edge (c + (a/2, 0, 0)); corners at c + (±a/2, ±a/2, 0)
//   figure-8  r = c + (w/2 sin φ, h/2 sin 2φ, 0) (a lemniscate of Gerono), starting at c
//   steps     points[i] held for hold_s each, in order, the last one held for ever
//   hold      point held for ever
//   recorded  rows (t_i, r_i) read from a CSV file (ReadRecordedReference): linear between
//             rows, r_0 held for t <= t_0 (the run starts at t = 0 whatever the file's first
//             time: a file starting at t_0 > 0 is held at its first row until then), the last
//             row held after the last time; times are the file's, in s
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace softmpc {

enum class ReferenceType { kCircle, kSquare, kFigure8, kSteps, kHold, kRecorded };
const char* ReferenceTypeName(ReferenceType type);

/// A recorded reference's rows: strictly increasing times (s) and one point (m) per time, at
/// least two rows. Immutable once read; shared by every copy of the spec.
struct RecordedTable {
  std::vector<double> time_s;
  std::vector<Eigen::Vector3d> points_m;
};

/// Reads a recorded reference from a CSV file: a header line of column names, then one row of
/// numbers per line, comma-separated (names and cells trimmed of spaces, blank lines skipped).
/// `time_column` gives the times (s), `columns` the three position columns (x, y, z, m); other
/// columns are not read. Throws std::runtime_error naming the file, the 1-based line and the
/// column on: an unreadable or empty file, a missing column (the header listed), a row with
/// another number of fields than the header, a cell that is not a finite number, times that do
/// not increase, fewer than two rows.
std::shared_ptr<const RecordedTable> ReadRecordedReference(const std::string& file,
                                                           const std::string& time_column,
                                                           const std::vector<std::string>& columns);

struct ReferenceSpec {
  ReferenceType type = ReferenceType::kHold;
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();  ///< circle, square, figure-8
  double radius_m = 0;                                 ///< circle
  double side_m = 0;                                   ///< square
  double width_m = 0;                                  ///< figure-8, extent along x
  double height_m = 0;                                 ///< figure-8, extent along y
  double period_s = 0;                                 ///< one lap
  double turns = 1;                                    ///< laps
  double start_angle_deg = 0;                          ///< circle: φ0
  bool clockwise = false;
  double start_s = 0;                               ///< hold the start point until then
  std::vector<Eigen::Vector3d> points;              ///< steps
  double hold_s = 0;                                ///< steps: time each point is held
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< hold
  std::string file;                                 ///< recorded: the CSV file (absolute)
  std::string time_column;                          ///< recorded: its time column
  std::vector<std::string> columns;                 ///< recorded: its x, y, z columns
  /// recorded: the rows read from `file` (null when the file was not read: a report reading
  /// the metadata of a run whose file is gone; At() is then NaN)
  std::shared_ptr<const RecordedTable> table;
};

/// A corner passage of a square reference: the reference reaches `point` at `time_s` moving
/// along `incoming` (unit) and leaves it along `outgoing`; `edge_time_s` is the time per edge.
struct CornerPassage {
  Eigen::Vector3d point;
  Eigen::Vector3d incoming, outgoing;
  double time_s = 0;
  double edge_time_s = 0;
};

class Reference {
 public:
  explicit Reference(ReferenceSpec spec);
  const ReferenceSpec& spec() const { return spec_; }
  /// r(t) (world, m).
  Eigen::Vector3d At(double t) const;
  /// Time at which the reference stops moving (start_s + turns·period for paths, the last
  /// row's time for a recorded one).
  double EndTime() const;
  /// Unit normal of the plane the path lies in (z for paths; z for steps, hold and recorded
  /// references too, whose in-plane error is then the horizontal one).
  Eigen::Vector3d PlaneNormal() const { return Eigen::Vector3d::UnitZ(); }
  /// Every corner passage of a square reference up to EndTime(); empty for other types.
  std::vector<CornerPassage> Corners() const;

 private:
  double Phase(double t) const;  ///< laps completed, clamped to [0, turns]
  ReferenceSpec spec_;
};

}  // namespace softmpc
