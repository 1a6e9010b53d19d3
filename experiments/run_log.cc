#include "experiments/run_log.h"

#include <fmt/core.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace softmpc {

std::vector<std::string> LogColumns(int nq, int nc) {
  std::vector<std::string> c{"time_s",  "ref_x_m", "ref_y_m", "ref_z_m",
                             "tip_x_m", "tip_y_m", "tip_z_m"};
  for (int i = 0; i < nq; ++i) c.push_back(fmt::format("q{}_rad", i));
  for (int i = 0; i < nq; ++i) c.push_back(fmt::format("dq{}_radps", i));
  for (int i = 0; i < nc; ++i) c.push_back(fmt::format("p_cmd{}_Pa", i));
  for (int i = 0; i < nc; ++i) c.push_back(fmt::format("p_meas{}_Pa", i));
  for (const char* s : {"solve_ms", "status", "fallback", "deadline_miss", "contacts"})
    c.push_back(s);
  return c;
}

namespace {

void Append(std::string& out, double v) { fmt::format_to(std::back_inserter(out), "{}", v); }

}  // namespace

std::string FormatLogCsv(const RunLog& log) {
  std::string out;
  const auto cols = LogColumns(log.nq, log.num_chambers);
  for (std::size_t i = 0; i < cols.size(); ++i) {
    if (i) out += ',';
    out += cols[i];
  }
  out += '\n';
  for (const LogRow& r : log.rows) {
    Append(out, r.time_s);
    for (int i = 0; i < 3; ++i) {
      out += ',';
      Append(out, r.ref[i]);
    }
    for (int i = 0; i < 3; ++i) {
      out += ',';
      Append(out, r.tip[i]);
    }
    for (int i = 0; i < log.nq; ++i) {
      out += ',';
      Append(out, i < r.q.size() ? r.q[i] : NAN);
    }
    for (int i = 0; i < log.nq; ++i) {
      out += ',';
      Append(out, i < r.dq.size() ? r.dq[i] : NAN);
    }
    for (int i = 0; i < log.num_chambers; ++i) {
      out += ',';
      Append(out, i < r.p_cmd.size() ? r.p_cmd[i] : NAN);
    }
    for (int i = 0; i < log.num_chambers; ++i) {
      out += ',';
      Append(out, i < r.p_meas.size() ? r.p_meas[i] : NAN);
    }
    out += ',';
    Append(out, r.solve_ms);
    fmt::format_to(std::back_inserter(out), ",{},{},{},{}\n", r.status, r.fallback ? 1 : 0,
                   r.deadline_miss ? 1 : 0, r.contacts);
  }
  return out;
}

namespace {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      f.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  f.push_back(cur);
  return f;
}

double ParseDouble(const std::string& s, const std::string& where) {
  if (s == "nan" || s == "-nan") return NAN;
  if (s == "inf") return INFINITY;
  if (s == "-inf") return -INFINITY;
  double v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) {
    throw std::runtime_error(fmt::format("{}: expected a number, got '{}'", where, s));
  }
  return v;
}

}  // namespace

RunLog ParseLogCsv(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(source + ": empty log");
  const auto header = SplitCsvLine(line);
  RunLog log;
  for (const auto& h : header) {
    if (h.rfind("q", 0) == 0 && h.size() > 4 && h.substr(h.size() - 4) == "_rad") ++log.nq;
    if (h.rfind("p_cmd", 0) == 0) ++log.num_chambers;
  }
  const auto expected = LogColumns(log.nq, log.num_chambers);
  if (header != expected) {
    throw std::runtime_error(fmt::format(
        "{}: header does not match the log schema (expected {} columns)", source, expected.size()));
  }
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const auto f = SplitCsvLine(line);
    if (f.size() != expected.size()) {
      throw std::runtime_error(
          fmt::format("{}:{}: {} fields, expected {}", source, line_no, f.size(), expected.size()));
    }
    std::size_t c = 0;
    auto num = [&]() {
      const std::size_t i = c++;
      return ParseDouble(f[i], fmt::format("{}:{} column {}", source, line_no, expected[i]));
    };
    LogRow r;
    r.time_s = num();
    for (int i = 0; i < 3; ++i) r.ref[i] = num();
    for (int i = 0; i < 3; ++i) r.tip[i] = num();
    r.q.resize(log.nq);
    r.dq.resize(log.nq);
    r.p_cmd.resize(log.num_chambers);
    r.p_meas.resize(log.num_chambers);
    for (int i = 0; i < log.nq; ++i) r.q[i] = num();
    for (int i = 0; i < log.nq; ++i) r.dq[i] = num();
    for (int i = 0; i < log.num_chambers; ++i) r.p_cmd[i] = num();
    for (int i = 0; i < log.num_chambers; ++i) r.p_meas[i] = num();
    r.solve_ms = num();
    r.status = f[c++];
    // Flags are 0 or 1, contacts a count: anything else is not a softmpc log (and a huge
    // double cast to int is undefined).
    auto count = [&](double max) {
      const std::size_t i = c;
      const double v = num();
      if (!(v >= 0 && v <= max) || v != std::floor(v)) {
        throw std::runtime_error(
            fmt::format("{}:{} column {}: expected an integer in [0, {}], got '{}'", source,
                        line_no, expected[i], max, f[i]));
      }
      return static_cast<int>(v);
    };
    r.fallback = count(1) != 0;
    r.deadline_miss = count(1) != 0;
    r.contacts = count(1e6);
    log.rows.push_back(std::move(r));
  }
  return log;
}

RunLog ReadLogCsv(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseLogCsv(ss.str(), file);
}

}  // namespace softmpc
