#include "identification/log.h"

#include <fmt/core.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <string_view>

namespace softmpc {

LogError::LogError(std::string file, int line, int column, std::string why)
    : std::runtime_error(
          line > 0 ? (column > 0 ? fmt::format("{}:{}: column {}: {}", file, line, column, why)
                                 : fmt::format("{}:{}: {}", file, line, why))
                   : fmt::format("{}: {}", file, why)),
      file_(std::move(file)),
      line_(line),
      column_(column),
      why_(std::move(why)) {}

const char* ToString(LogFormat format) {
  switch (format) {
    case LogFormat::kAuto: return "auto";
    case LogFormat::kSoftmpcRun: return "softmpc-run";
    case LogFormat::kValveStep: return "lab-valve-step";
    case LogFormat::kLabMpc: return "lab-mpc";
  }
  return "?";
}

bool LogReadOptions::IsValid(std::string* why) const {
  if (!(lab_pressure_to_pa > 0)) {
    *why = "lab_pressure_to_pa must be > 0";
    return false;
  }
  if (lab_theta_y_sign != 1.0 && lab_theta_y_sign != -1.0) {
    *why = "lab_theta_y_sign must be +1 or -1";
    return false;
  }
  if (!(max_skipped_fraction >= 0 && max_skipped_fraction <= 1)) {
    *why = "max_skipped_fraction must be in [0, 1]";
    return false;
  }
  if (!(max_abs_pressure_pa > 0) || !(min_pressure_pa <= 0) || !(max_abs_curvature_rad > 0) ||
      !(max_abs_rate_radps > 0) || !(max_abs_time_s > 0)) {
    *why = "bounds must be > 0 (min_pressure_pa <= 0)";
    return false;
  }
  if (!(min_interval_s >= 0) || !(min_relative_interval >= 0 && min_relative_interval < 1)) {
    *why = "min_interval_s must be >= 0 and min_relative_interval in [0, 1)";
    return false;
  }
  if (progress_rows < 1) {
    *why = "progress_rows must be >= 1";
    return false;
  }
  return true;
}

std::vector<std::pair<int, int>> TimeSeriesLog::ContiguousPieces(double max_gap_s) const {
  std::vector<std::pair<int, int>> pieces;
  std::vector<int> starts = piece_starts;
  if (max_gap_s > 0)
    for (int k = 1; k < size(); ++k)
      if (time[k] - time[k - 1] > max_gap_s) starts.push_back(k);
  std::sort(starts.begin(), starts.end());
  starts.erase(std::unique(starts.begin(), starts.end()), starts.end());
  if (starts.empty() || starts.front() != 0) starts.insert(starts.begin(), 0);
  for (size_t i = 0; i < starts.size(); ++i) {
    int end = i + 1 < starts.size() ? starts[i + 1] : size();
    if (end > starts[i]) pieces.emplace_back(starts[i], end);
  }
  return pieces;
}

namespace {

std::string Trim(const std::string& s) {
  size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string_view TrimView(std::string_view s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(Trim(field));
  if (!line.empty() && line.back() == ',') fields.push_back("");
  return fields;
}

// The fields of a data row as views into `line` (trimmed), into a reused vector: no allocation
// per row. Same fields as SplitCsv.
void SplitCsvViews(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  size_t start = 0;
  for (;;) {
    const size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      if (start < line.size()) fields->push_back(TrimView(line.substr(start)));
      else if (!line.empty() && line.back() == ',') fields->push_back({});
      return;
    }
    fields->push_back(TrimView(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

enum class FieldKind { kNumber, kMissing, kNonFinite, kGarbage };

FieldKind ParseField(std::string_view s, double* value) {
  if (s.empty()) return FieldKind::kMissing;
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  if (*begin == '+') ++begin;
  auto [ptr, ec] = std::from_chars(begin, end, *value);
  if (ec != std::errc() || ptr != end) {
    // from_chars rejects some spellings of NaN ("-nan(ind)", "NaN" is accepted); treat any
    // word starting with nan/inf as non-finite, anything else as garbage.
    std::string lower;
    for (char c : s) lower.push_back(static_cast<char>(std::tolower(c)));
    if (lower.find("nan") != std::string::npos || lower.find("inf") != std::string::npos)
      return FieldKind::kNonFinite;
    return FieldKind::kGarbage;
  }
  return std::isfinite(*value) ? FieldKind::kNumber : FieldKind::kNonFinite;
}

// Where each signal of the log comes from: column index per entry, and a scale per entry.
// No arm's tip is a kilometre from its base: a larger logged tip is garbage, said at its line.
constexpr double kMaxAbsTipM = 1000;

struct ColumnMap {
  int time = -1;
  std::vector<int> q, dq, p_cmd, p_meas;
  std::vector<int> tip;  // x, y, z, or empty: the log has no tip columns
  std::vector<double> q_scale;
  double pressure_scale = 1.0;
};

// Collects "<prefix><index><suffix>" columns into a dense 0..n-1 list; throws on a gap.
std::vector<int> CollectIndexed(const std::vector<std::string>& header, const std::regex& re,
                                const std::string& what, const std::string& file) {
  std::map<int, int> found;
  for (int c = 0; c < static_cast<int>(header.size()); ++c) {
    std::smatch m;
    if (std::regex_match(header[c], m, re)) found[std::stoi(m[1].str())] = c;
  }
  std::vector<int> cols;
  for (auto [index, col] : found) {
    if (index != static_cast<int>(cols.size()))
      throw LogError(file, 1, 0,
                     fmt::format("{} columns must be numbered 0, 1, 2, ... without gaps; "
                                 "index {} is missing",
                                 what, cols.size()));
    cols.push_back(col);
  }
  return cols;
}

LogFormat DetectFormat(const std::vector<std::string>& header) {
  for (const auto& h : header) {
    if (h == "time_s") return LogFormat::kSoftmpcRun;
    if (h == "time(sec)") return LogFormat::kValveStep;
    if (h == "timestamp") return LogFormat::kLabMpc;
  }
  return LogFormat::kAuto;
}

ColumnMap MapColumns(LogFormat format, const std::vector<std::string>& header,
                     const LogReadOptions& options, const std::string& file) {
  ColumnMap map;
  auto find = [&](const std::string& name) -> int {
    for (int c = 0; c < static_cast<int>(header.size()); ++c)
      if (header[c] == name) return c;
    return -1;
  };
  auto require = [&](const std::string& name) {
    int c = find(name);
    if (c < 0)
      throw LogError(file, 1, 0,
                     fmt::format("header: expected a column '{}' ({} format)", name,
                                 ToString(format)));
    return c;
  };
  // The tip's three columns, if every one is there (optional: no fit needs them but the twin's).
  auto optional_xyz = [&](const char* x, const char* y, const char* z) {
    std::vector<int> cols;
    for (const char* name : {x, y, z}) {
      const auto it = std::find(header.begin(), header.end(), name);
      if (it == header.end()) return std::vector<int>{};
      cols.push_back(static_cast<int>(it - header.begin()));
    }
    return cols;
  };
  switch (format) {
    case LogFormat::kSoftmpcRun: {
      map.time = require("time_s");
      map.tip = optional_xyz("tip_x_m", "tip_y_m", "tip_z_m");
      map.q = CollectIndexed(header, std::regex(R"(q(\d+)_rad)"), "q<i>_rad", file);
      map.dq = CollectIndexed(header, std::regex(R"(dq(\d+)_rad(ps|_per_s|_s))"),
                              "dq<i>_radps", file);
      map.p_cmd = CollectIndexed(header, std::regex(R"(p_cmd(\d+)_Pa)"), "p_cmd<j>_Pa", file);
      map.p_meas = CollectIndexed(header, std::regex(R"(p_meas(\d+)_Pa)"), "p_meas<j>_Pa", file);
      // `softmpc simulate` names the measured pressures p<j>_Pa.
      if (map.p_meas.empty())
        map.p_meas = CollectIndexed(header, std::regex(R"(p(\d+)_Pa)"), "p<j>_Pa", file);
      map.q_scale.assign(map.q.size(), 1.0);
      break;
    }
    case LogFormat::kValveStep: {
      map.time = require("time(sec)");
      map.p_cmd = CollectIndexed(header, std::regex(R"(p_des\[(\d+)\])"), "p_des[j]", file);
      map.p_meas = CollectIndexed(header, std::regex(R"(p_meas\[(\d+)\])"), "p_meas[j]", file);
      if (map.p_cmd.empty()) require("p_des[0]");
      if (map.p_meas.size() != map.p_cmd.size())
        throw LogError(file, 1, 0,
                       fmt::format("header: expected as many p_meas[j] as p_des[j] columns, "
                                   "found {} and {}",
                                   map.p_meas.size(), map.p_cmd.size()));
      map.pressure_scale = options.lab_pressure_to_pa;
      break;
    }
    case LogFormat::kLabMpc: {
      map.time = require("timestamp");
      map.tip = optional_xyz("x", "y", "z");
      map.q = CollectIndexed(header, std::regex(R"(q_(\d+))"), "q_i", file);
      map.p_cmd = CollectIndexed(header, std::regex(R"(p_(\d+))"), "p_j", file);
      if (map.q.empty()) require("q_0");
      if (map.p_cmd.empty()) require("p_0");
      for (size_t i = 0; i < map.q.size(); ++i)
        map.q_scale.push_back(i % 2 == 1 ? options.lab_theta_y_sign : 1.0);
      map.pressure_scale = options.lab_pressure_to_pa;
      break;
    }
    case LogFormat::kAuto:
      throw LogError(file, 1, 0,
                     "header: expected a softmpc run log (column 'time_s'), a lab valve log "
                     "('time(sec)') or a lab MPC log ('timestamp')");
  }
  if (map.p_cmd.empty() && map.p_meas.empty())
    throw LogError(file, 1, 0, "header: expected chamber pressure columns, found none");
  if (!map.q.empty() && map.q.size() % 2 != 0)
    throw LogError(file, 1, 0,
                   fmt::format("header: expected an even number of q columns (θx, θy per "
                               "section), found {}",
                               map.q.size()));
  if (!map.dq.empty() && map.dq.size() != map.q.size())
    throw LogError(file, 1, 0,
                   fmt::format("header: expected as many dq as q columns, found {} and {}",
                               map.dq.size(), map.q.size()));
  if (!map.p_cmd.empty() && !map.p_meas.empty() && map.p_cmd.size() != map.p_meas.size())
    throw LogError(file, 1, 0,
                   fmt::format("header: expected as many measured as commanded pressure "
                               "columns, found {} and {}",
                               map.p_meas.size(), map.p_cmd.size()));
  return map;
}

}  // namespace

namespace {

// A signal's values as they are read, one buffer per column (no allocation per row); turned
// into the Eigen matrix a column at a time, each buffer freed as it is copied, so the peak is
// the data and one column.
struct RowBuffer {
  explicit RowBuffer(std::size_t c) : columns(c) {}
  std::vector<std::vector<double>> columns;
  void Reserve(std::size_t rows) {
    for (auto& c : columns) c.reserve(rows);
  }
  // The rows as an Eigen matrix (0×0 without columns); frees the buffers.
  Eigen::MatrixXd Take(int rows) {
    if (columns.empty()) return Eigen::MatrixXd();
    Eigen::MatrixXd m(rows, static_cast<Eigen::Index>(columns.size()));
    for (size_t c = 0; c < columns.size(); ++c) {
      m.col(static_cast<Eigen::Index>(c)) = Eigen::Map<const Eigen::VectorXd>(columns[c].data(), rows);
      std::vector<double>().swap(columns[c]);
    }
    return m;
  }
};

// Sample intervals that no logger of an arm produces: one below options.min_interval_s (time
// not in seconds, or a repeated timestamp), or below min_relative_interval × the log's median (a
// garbled timestamp). Every fit divides by these intervals; they are refused with the line.
void CheckSampleIntervals(const std::string& file, const std::string& time_column,
                          int time_col, const std::vector<double>& t,
                          const std::vector<int>& lines, const LogReadOptions& options) {
  const size_t n = t.size();
  if (n < 2) return;
  std::vector<double> dt(n - 1);
  for (size_t k = 1; k < n; ++k) dt[k - 1] = t[k] - t[k - 1];
  auto refuse = [&](size_t k, const std::string& why) {
    throw LogError(file, lines[k], time_col + 1,
                   fmt::format("({}) {} s is {:.3g} s after the previous sample (line {}): {}",
                               time_column, t[k], dt[k - 1], lines[k - 1], why));
  };
  for (size_t k = 1; k < n; ++k)
    if (dt[k - 1] < options.min_interval_s)
      refuse(k, fmt::format("below {:g} s, not a sampling time (a repeated timestamp, or time "
                            "not in seconds)",
                            options.min_interval_s));
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double floor = options.min_relative_interval * median;
  for (size_t k = 1; k < n; ++k)
    if (dt[k - 1] < floor)
      refuse(k, fmt::format("less than {:g} of the log's median interval {:.3g} s, a garbled "
                            "timestamp, not a sampling time",
                            options.min_relative_interval, median));
}

}  // namespace

TimeSeriesLog ReadLog(const std::filesystem::path& path, const LogReadOptions& options) {
  const std::string file = path.string();
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("LogReadOptions: " + why);
  std::ifstream in(path);
  if (!in) throw LogError(file, 0, 0, "cannot open file");
  std::string line;
  if (!std::getline(in, line) || Trim(line).empty())
    throw LogError(file, 1, 0, "expected a header line, found an empty file");
  std::vector<std::string> header = SplitCsv(line);
  LogFormat format = options.format == LogFormat::kAuto ? DetectFormat(header) : options.format;
  ColumnMap map = MapColumns(format, header, options, file);

  TimeSeriesLog log;
  log.source = file;
  log.format = format;
  std::vector<double> t;
  std::vector<int> lines;  // file line of each kept sample
  RowBuffer q(map.q.size()), dq(map.dq.size()), pc(map.p_cmd.size()), pm(map.p_meas.size()),
      tip(map.tip.size());
  if (options.expected_rows > 0 && options.expected_rows < 2000000000) {
    const auto rows = static_cast<size_t>(options.expected_rows);
    for (RowBuffer* b : {&q, &dq, &pc, &pm, &tip}) b->Reserve(rows);
    t.reserve(rows);
    lines.reserve(rows);
  }
  int line_no = 1;
  int data_rows = 0;
  std::size_t row_warnings = 0;
  bool hole = false;
  std::vector<double> values(header.size());
  std::vector<std::string_view> fields;
  // Only the columns the log maps are parsed; others (status text) are ignored.
  std::vector<size_t> used = {static_cast<size_t>(map.time)};
  for (const auto* cols : {&map.q, &map.dq, &map.p_cmd, &map.p_meas, &map.tip})
    for (int c : *cols) used.push_back(static_cast<size_t>(c));
  while (std::getline(in, line)) {
    ++line_no;
    if (TrimView(line).empty()) continue;
    ++data_rows;
    if (options.progress && data_rows % options.progress_rows == 0)
      options.progress(data_rows, line_no);
    SplitCsvViews(line, &fields);
    if (fields.size() != header.size())
      throw LogError(file, line_no, 0,
                     fmt::format("expected {} comma-separated fields (as in the header), "
                                 "found {}",
                                 header.size(), fields.size()));
    std::string bad;
    for (size_t c : used) {
      FieldKind kind = ParseField(fields[c], &values[c]);
      if (kind == FieldKind::kGarbage)
        throw LogError(file, line_no, static_cast<int>(c) + 1,
                       fmt::format("({}) expected a number, found '{}'", header[c], fields[c]));
      if (kind != FieldKind::kNumber && bad.empty())
        bad = fmt::format("column {} ({}) is {}", c + 1, header[c],
                          kind == FieldKind::kMissing ? "empty" : "not finite");
    }
    if (!bad.empty()) {
      log.skipped.push_back(line_no);
      // The first rows each get a warning; the count says how many more there are.
      if (row_warnings++ < kMaxRowWarnings)
        log.warnings.push_back(fmt::format("{}:{}: row skipped: {}", file, line_no, bad));
      hole = true;
      continue;
    }
    // Physical bounds, on the converted values (SI).
    auto check = [&](const std::vector<int>& cols, double scale, double lo, double hi,
                     const char* unit) {
      for (size_t i = 0; i < cols.size(); ++i) {
        const double v = values[cols[i]] * scale;
        if (!(v >= lo && v <= hi))
          throw LogError(file, line_no, cols[i] + 1,
                         fmt::format("({}) {} {} is outside the physical range [{}, {}] {}",
                                     header[cols[i]], v, unit, lo, hi, unit));
      }
    };
    check({map.time}, 1.0, -options.max_abs_time_s, options.max_abs_time_s, "s");
    for (const auto* cols : {&map.p_cmd, &map.p_meas})
      check(*cols, map.pressure_scale, options.min_pressure_pa, options.max_abs_pressure_pa, "Pa");
    check(map.q, 1.0, -options.max_abs_curvature_rad, options.max_abs_curvature_rad, "rad");
    check(map.tip, 1.0, -kMaxAbsTipM, kMaxAbsTipM, "m");
    check(map.dq, 1.0, -options.max_abs_rate_radps, options.max_abs_rate_radps, "rad/s");
    double time = values[map.time];
    if (!t.empty() && !(time > t.back()))
      throw LogError(file, line_no, map.time + 1,
                     fmt::format("({}) expected time to increase, found {} after {}",
                                 header[map.time], time, t.back()));
    if (hole && !t.empty()) log.piece_starts.push_back(static_cast<int>(t.size()));
    hole = false;
    t.push_back(time);
    lines.push_back(line_no);
    auto take = [&](const std::vector<int>& cols, double scale, const std::vector<double>* per,
                    RowBuffer& out) {
      for (size_t i = 0; i < cols.size(); ++i)
        out.columns[i].push_back(values[cols[i]] * scale * (per ? (*per)[i] : 1.0));
    };
    take(map.q, 1.0, &map.q_scale, q);
    take(map.dq, 1.0, &map.q_scale, dq);
    take(map.p_cmd, map.pressure_scale, nullptr, pc);
    take(map.p_meas, map.pressure_scale, nullptr, pm);
    take(map.tip, 1.0, nullptr, tip);
  }
  if (t.size() < 2)
    throw LogError(file, 0, 0,
                   fmt::format("expected at least 2 usable data rows, found {} ({} skipped)",
                               t.size(), log.skipped.size()));
  if (data_rows > 0 &&
      static_cast<double>(log.skipped.size()) > options.max_skipped_fraction * data_rows)
    throw LogError(file, 0, 0,
                   fmt::format("{} of {} data rows have NaN or missing values (more than {:.0f} "
                               "% allowed)",
                               log.skipped.size(), data_rows, 100 * options.max_skipped_fraction));
  CheckSampleIntervals(file, header[map.time], map.time, t, lines, options);
  if (!log.skipped.empty())
    log.warnings.insert(
        log.warnings.begin(),
        log.skipped.size() > kMaxRowWarnings
            ? fmt::format("{}: {} row(s) with NaN or missing values skipped (the first {} "
                          "below)",
                          file, log.skipped.size(), kMaxRowWarnings)
            : fmt::format("{}: {} row(s) with NaN or missing values skipped", file,
                          log.skipped.size()));
  log.piece_starts.insert(log.piece_starts.begin(), 0);
  const int n = static_cast<int>(t.size());
  std::vector<int>().swap(lines);
  log.time = Eigen::Map<Eigen::VectorXd>(t.data(), n);
  std::vector<double>().swap(t);
  log.q = q.Take(n);
  log.dq = dq.Take(n);
  log.p_cmd = pc.Take(n);
  log.p_meas = pm.Take(n);
  log.tip = tip.Take(n);
  return log;
}

LogExtent MeasureLog(const std::filesystem::path& path, const LogReadOptions& options) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LogError(file, 0, 0, "cannot open file");
  std::string header_line;
  if (!std::getline(in, header_line) || Trim(header_line).empty())
    throw LogError(file, 1, 0, "expected a header line, found an empty file");
  const std::vector<std::string> header = SplitCsv(header_line);
  const LogFormat format =
      options.format == LogFormat::kAuto ? DetectFormat(header) : options.format;
  const ColumnMap map = MapColumns(format, header, options, file);
  LogExtent extent;
  std::error_code ec;
  extent.bytes = std::filesystem::file_size(path, ec);
  // Lines in 1 MB chunks: a line is a data row if it holds a character other than blanks.
  std::vector<char> buf(1 << 20);
  std::streamoff offset = in.tellg(), line_start = offset, first_row = -1, last_row = -1;
  bool blank = true;
  auto end_line = [&]() {
    if (!blank) {
      ++extent.rows;
      if (first_row < 0) first_row = line_start;
      last_row = line_start;
    }
    blank = true;
  };
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize got = in.gcount();
    for (std::streamsize i = 0; i < got; ++i) {
      const char c = buf[static_cast<size_t>(i)];
      if (c == '\n') {
        end_line();
        line_start = offset + i + 1;
      } else if (blank && c != ' ' && c != '\t' && c != '\r') {
        blank = false;
      }
    }
    offset += got;
  }
  end_line();  // a last line without a newline
  auto time_at = [&](std::streamoff at, double* t) {
    std::ifstream again(path, std::ios::binary);
    again.seekg(at);
    std::string line;
    if (!std::getline(again, line)) return false;
    std::vector<std::string_view> fields;
    SplitCsvViews(line, &fields);
    return static_cast<int>(fields.size()) > map.time &&
           ParseField(fields[static_cast<size_t>(map.time)], t) == FieldKind::kNumber;
  };
  double t0 = 0, t1 = 0;
  if (extent.rows >= 2 && time_at(first_row, &t0) && time_at(last_row, &t1) && t1 > t0)
    extent.span_s = t1 - t0;
  return extent;
}

void WriteRunLog(const TimeSeriesLog& log, const std::filesystem::path& file) {
  std::ofstream out(file);
  if (!out) throw std::runtime_error("cannot write " + file.string());
  out << "time_s";
  for (int i = 0; i < log.q.cols() && log.has_q(); ++i) out << ",q" << i << "_rad";
  for (int i = 0; i < log.dq.cols() && log.has_dq(); ++i) out << ",dq" << i << "_radps";
  for (int j = 0; j < log.p_cmd.cols() && log.has_p_cmd(); ++j) out << ",p_cmd" << j << "_Pa";
  for (int j = 0; j < log.p_meas.cols() && log.has_p_meas(); ++j) out << ",p_meas" << j << "_Pa";
  out << "\n";
  for (int k = 0; k < log.size(); ++k) {
    out << fmt::format("{:.17g}", log.time[k]);
    auto row = [&](const Eigen::MatrixXd& m) {
      if (m.rows() == 0) return;
      for (int i = 0; i < m.cols(); ++i) out << fmt::format(",{:.17g}", m(k, i));
    };
    row(log.q);
    row(log.dq);
    row(log.p_cmd);
    row(log.p_meas);
    out << "\n";
  }
}

}  // namespace softmpc
