#include "optimal_control/qp_dump.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

namespace softmpc {
namespace {

constexpr char kMagic[8] = {'S', 'M', 'Q', 'P', 'D', 'U', 'M', 'P'};
constexpr char kRecordTag[4] = {'Q', 'R', 'E', 'C'};
constexpr char kFooterTag[4] = {'Q', 'E', 'N', 'D'};
constexpr std::uint32_t kVersion = 1;
// Block encodings (docs/solver.md).
enum : std::uint8_t { kZero = 0, kConstant = 1, kSameAsPrevious = 2, kSparse = 3, kDense = 4 };

std::uint64_t Fnv1a(const char* data, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

std::uint64_t Bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// Little-endian serialisation (the byte order is fixed by the format, not the host).
class Encoder {
 public:
  explicit Encoder(std::string* out) : out_(out) {}
  void U8(std::uint8_t v) { out_->push_back(static_cast<char>(v)); }
  void U32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) U8(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void U64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) U8(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void I32(std::int32_t v) { U32(static_cast<std::uint32_t>(v)); }
  void I64(std::int64_t v) { U64(static_cast<std::uint64_t>(v)); }
  void F64(double v) { U64(Bits(v)); }
  void Bytes(const char* p, std::size_t n) { out_->append(p, n); }
  // A block of n doubles (column-major), `prev` the same block of the previous stage or null.
  void Block(const double* v, Eigen::Index n, const double* prev, Eigen::Index prev_n) {
    Eigen::Index nonzero = 0;
    bool constant = n > 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      nonzero += Bits(v[i]) != 0;
      constant = constant && Bits(v[i]) == Bits(v[0]);
    }
    if (nonzero == 0) return U8(kZero);
    if (prev && prev_n == n) {
      bool same = true;
      for (Eigen::Index i = 0; i < n && same; ++i) same = Bits(v[i]) == Bits(prev[i]);
      if (same) return U8(kSameAsPrevious);
    }
    if (constant) {
      U8(kConstant);
      return F64(v[0]);
    }
    const Eigen::Index sparse_bytes = (n + 7) / 8 + 8 * nonzero;
    if (sparse_bytes < 8 * n) {
      U8(kSparse);
      for (Eigen::Index i = 0; i < n; i += 8) {
        std::uint8_t mask = 0;
        for (Eigen::Index j = i; j < std::min(n, i + 8); ++j)
          if (Bits(v[j]) != 0) mask |= static_cast<std::uint8_t>(1u << (j - i));
        U8(mask);
      }
      for (Eigen::Index i = 0; i < n; ++i)
        if (Bits(v[i]) != 0) F64(v[i]);
      return;
    }
    U8(kDense);
    for (Eigen::Index i = 0; i < n; ++i) F64(v[i]);
  }
  template <typename M>
  void Blocks(const std::vector<M>& blocks, int k) {
    const M* prev = k > 0 ? &blocks[k - 1] : nullptr;
    Block(blocks[k].data(), blocks[k].size(), prev ? prev->data() : nullptr,
          prev ? prev->size() : -1);
  }

 private:
  std::string* out_;
};

struct DecodeError {
  std::string why;
};

class Decoder {
 public:
  Decoder(const char* p, std::size_t n) : p_(p), end_(p + n) {}
  std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }
  void Need(std::size_t n, const char* what) {
    if (left() < n) throw DecodeError{std::string("truncated in ") + what};
  }
  std::uint8_t U8(const char* what) {
    Need(1, what);
    return static_cast<std::uint8_t>(*p_++);
  }
  std::uint32_t U32(const char* what) {
    Need(4, what);
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(static_cast<unsigned char>(p_[i])) << (8 * i);
    p_ += 4;
    return v;
  }
  std::uint64_t U64(const char* what) {
    Need(8, what);
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t(static_cast<unsigned char>(p_[i])) << (8 * i);
    p_ += 8;
    return v;
  }
  std::int32_t I32(const char* what) { return static_cast<std::int32_t>(U32(what)); }
  std::int64_t I64(const char* what) { return static_cast<std::int64_t>(U64(what)); }
  double F64(const char* what) {
    const std::uint64_t b = U64(what);
    double v;
    std::memcpy(&v, &b, sizeof v);
    return v;
  }
  const char* Bytes(std::size_t n, const char* what) {
    Need(n, what);
    const char* p = p_;
    p_ += n;
    return p;
  }
  void Block(double* v, Eigen::Index n, const double* prev, Eigen::Index prev_n,
             const char* what) {
    const std::uint8_t kind = U8(what);
    switch (kind) {
      case kZero:
        std::fill(v, v + n, 0.0);
        return;
      case kConstant:
        std::fill(v, v + n, F64(what));
        return;
      case kSameAsPrevious:
        if (!prev || prev_n != n)
          throw DecodeError{std::string(what) + ": 'same as the previous stage' without one"};
        std::copy(prev, prev + n, v);
        return;
      case kSparse: {
        const char* mask = Bytes(static_cast<std::size_t>((n + 7) / 8), what);
        for (Eigen::Index i = 0; i < n; ++i)
          v[i] = (static_cast<unsigned char>(mask[i / 8]) >> (i % 8)) & 1u ? F64(what) : 0.0;
        return;
      }
      case kDense:
        for (Eigen::Index i = 0; i < n; ++i) v[i] = F64(what);
        return;
      default:
        throw DecodeError{std::string(what) + ": unknown block encoding " + std::to_string(kind)};
    }
  }
  template <typename M>
  void Blocks(std::vector<M>* blocks, int k, const char* what) {
    M* prev = k > 0 ? &(*blocks)[k - 1] : nullptr;
    Block((*blocks)[k].data(), (*blocks)[k].size(), prev ? prev->data() : nullptr,
          prev ? prev->size() : -1, what);
  }

 private:
  const char* p_;
  const char* end_;
};

void EncodeOptions(Encoder* e, const RiccatiQpOptions& o) {
  e->I32(o.max_iterations);
  e->F64(o.tolerance);
  e->F64(o.regularization);
  e->F64(o.acceptable_tolerance);
  e->U8(o.warm_start);
  e->U8(o.polish);
}

RiccatiQpOptions DecodeOptions(Decoder* d) {
  RiccatiQpOptions o;
  o.max_iterations = d->I32("the options");
  o.tolerance = d->F64("the options");
  o.regularization = d->F64("the options");
  o.acceptable_tolerance = d->F64("the options");
  o.warm_start = d->U8("the options") != 0;
  o.polish = d->U8("the options") != 0;
  return o;
}

// The vectors x_k (nx_k) and u_k (nu_k) of a start or a result.
void EncodePrimal(Encoder* e, const StageQp& qp, const std::vector<Eigen::VectorXd>& x,
                  const std::vector<Eigen::VectorXd>& u, const char* what) {
  if (static_cast<int>(x.size()) != qp.horizon + 1 || static_cast<int>(u.size()) != qp.horizon + 1)
    throw std::invalid_argument(std::string("QpDumpWriter: ") + what + " has the wrong horizon");
  for (int k = 0; k <= qp.horizon; ++k) {
    if (x[k].size() != qp.nx[k] || u[k].size() != qp.nu[k])
      throw std::invalid_argument(std::string("QpDumpWriter: ") + what + " has the wrong sizes");
    e->Blocks(x, k);
    e->Blocks(u, k);
  }
}

void DecodePrimal(Decoder* d, const StageQp& qp, std::vector<Eigen::VectorXd>* x,
                  std::vector<Eigen::VectorXd>* u, const char* what) {
  x->resize(qp.horizon + 1);
  u->resize(qp.horizon + 1);
  for (int k = 0; k <= qp.horizon; ++k) {
    (*x)[k].resize(qp.nx[k]);
    (*u)[k].resize(qp.nu[k]);
    d->Blocks(x, k, what);
    d->Blocks(u, k, what);
  }
}

void DecodeRecord(Decoder* d, QpRecord* r) {
  r->index = d->I64("the index");
  const std::int32_t N = d->I32("the horizon");
  if (N < 1 || N > 100000) throw DecodeError{"implausible horizon " + std::to_string(N)};
  std::vector<int> nx(N + 1), nu(N + 1), ng(N + 1);
  for (auto* v : {&nx, &nu, &ng})
    for (int& n : *v) {
      n = d->I32("the stage sizes");
      if (n < 0 || n > 100000) throw DecodeError{"implausible stage size " + std::to_string(n)};
    }
  StageQp& qp = r->qp;
  qp.Resize(nx, nu, ng);
  for (int k = 0; k <= N; ++k) {
    d->Blocks(&qp.Q, k, "Q");
    d->Blocks(&qp.S, k, "S");
    d->Blocks(&qp.R, k, "R");
    d->Blocks(&qp.q, k, "q");
    d->Blocks(&qp.r, k, "r");
    if (k < N) {
      d->Blocks(&qp.A, k, "A");
      d->Blocks(&qp.B, k, "B");
      d->Blocks(&qp.b, k, "b");
    }
    d->Blocks(&qp.x_lo, k, "x_lo");
    d->Blocks(&qp.x_hi, k, "x_hi");
    d->Blocks(&qp.u_lo, k, "u_lo");
    d->Blocks(&qp.u_hi, k, "u_hi");
    d->Blocks(&qp.C, k, "C");
    d->Blocks(&qp.D, k, "D");
    d->Blocks(&qp.g_lo, k, "g_lo");
    d->Blocks(&qp.g_hi, k, "g_hi");
    d->Blocks(&qp.soft_quadratic, k, "soft_quadratic");
    d->Blocks(&qp.soft_linear, k, "soft_linear");
  }
  DecodePrimal(d, qp, &r->start_x, &r->start_u, "the start");
  const std::int32_t status = d->I32("the status");
  if (status < 0 || status > static_cast<int>(QpStatus::kAcceptable))
    throw DecodeError{"unknown status " + std::to_string(status)};
  r->status = static_cast<QpStatus>(status);
  r->iterations = d->I32("the iterations");
  r->objective = d->F64("the objective");
  r->polished = d->U8("the polish flag") != 0;
  r->res_stationarity = d->F64("the residuals");
  r->res_equality = d->F64("the residuals");
  r->res_inequality = d->F64("the residuals");
  r->mu = d->F64("the residuals");
  DecodePrimal(d, qp, &r->x, &r->u, "the solution");
  if (d->left() != 0)
    throw DecodeError{std::to_string(d->left()) + " bytes left over after the solution"};
}

}  // namespace

QpDumpWriter::QpDumpWriter(const std::string& path, const RiccatiQpOptions& options,
                           const std::string& description)
    : path_(path) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_)
    throw std::runtime_error("cannot open the QP dump '" + path + "' for writing: " +
                             std::strerror(errno));
  std::string header;
  Encoder e(&header);
  e.Bytes(kMagic, sizeof kMagic);
  e.U32(kVersion);
  EncodeOptions(&e, options);
  e.U32(static_cast<std::uint32_t>(description.size()));
  e.Bytes(description.data(), description.size());
  if (std::fwrite(header.data(), 1, header.size(), file_) != header.size())
    throw std::runtime_error("cannot write the QP dump '" + path + "'");
}

QpDumpWriter::~QpDumpWriter() {
  try {
    Close();
  } catch (...) {
  }
}

void QpDumpWriter::Close() {
  if (!file_) return;
  std::string footer;
  Encoder e(&footer);
  e.Bytes(kFooterTag, sizeof kFooterTag);
  e.U32(static_cast<std::uint32_t>(count_));
  const bool ok = std::fwrite(footer.data(), 1, footer.size(), file_) == footer.size();
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) throw std::runtime_error("cannot write the QP dump '" + path_ + "'");
}

void QpDumpWriter::SetStart(const RiccatiQpSolution& start) {
  start_x_ = start.x;
  start_u_ = start.u;
}

void QpDumpWriter::Write(const StageQp& qp, const RiccatiQpSolution& result) {
  const double residuals[4] = {result.res_stationarity, result.res_equality,
                               result.res_inequality, result.mu};
  if (static_cast<int>(start_x_.size()) != qp.horizon + 1) {  // no SetStart: the origin
    start_x_.resize(qp.horizon + 1);
    start_u_.resize(qp.horizon + 1);
    for (int k = 0; k <= qp.horizon; ++k) {
      start_x_[k].setZero(qp.nx[k]);
      start_u_[k].setZero(qp.nu[k]);
    }
  }
  WriteRecord(next_index_, qp, start_x_, start_u_, result.status, result.iterations,
              result.objective, result.polished, residuals, result.x, result.u);
  ++next_index_;
}

void QpDumpWriter::Write(const QpRecord& r) {
  const double residuals[4] = {r.res_stationarity, r.res_equality, r.res_inequality, r.mu};
  WriteRecord(r.index, r.qp, r.start_x, r.start_u, r.status, r.iterations, r.objective,
              r.polished, residuals, r.x, r.u);
  next_index_ = r.index + 1;
}

void QpDumpWriter::WriteRecord(std::int64_t index, const StageQp& qp,
                               const std::vector<Eigen::VectorXd>& sx,
                               const std::vector<Eigen::VectorXd>& su, QpStatus status,
                               int iterations, double objective, bool polished,
                               const double residuals[4], const std::vector<Eigen::VectorXd>& x,
                               const std::vector<Eigen::VectorXd>& u) {
  if (!file_) throw std::runtime_error("the QP dump '" + path_ + "' is closed");
  const int N = qp.horizon;
  buffer_.clear();
  Encoder e(&buffer_);
  e.I64(index);
  e.I32(N);
  for (const auto* v : {&qp.nx, &qp.nu, &qp.ng})
    for (int n : *v) e.I32(n);
  for (int k = 0; k <= N; ++k) {
    e.Blocks(qp.Q, k);
    e.Blocks(qp.S, k);
    e.Blocks(qp.R, k);
    e.Blocks(qp.q, k);
    e.Blocks(qp.r, k);
    if (k < N) {
      e.Blocks(qp.A, k);
      e.Blocks(qp.B, k);
      e.Blocks(qp.b, k);
    }
    e.Blocks(qp.x_lo, k);
    e.Blocks(qp.x_hi, k);
    e.Blocks(qp.u_lo, k);
    e.Blocks(qp.u_hi, k);
    e.Blocks(qp.C, k);
    e.Blocks(qp.D, k);
    e.Blocks(qp.g_lo, k);
    e.Blocks(qp.g_hi, k);
    e.Blocks(qp.soft_quadratic, k);
    e.Blocks(qp.soft_linear, k);
  }
  EncodePrimal(&e, qp, sx, su, "the start");
  e.I32(static_cast<std::int32_t>(status));
  e.I32(iterations);
  e.F64(objective);
  e.U8(polished);
  for (int i = 0; i < 4; ++i) e.F64(residuals[i]);
  EncodePrimal(&e, qp, x, u, "the solution");
  std::string head;
  Encoder h(&head);
  h.Bytes(kRecordTag, sizeof kRecordTag);
  h.U32(static_cast<std::uint32_t>(buffer_.size()));
  std::string tail;
  Encoder t(&tail);
  t.U64(Fnv1a(buffer_.data(), buffer_.size()));
  const bool ok = std::fwrite(head.data(), 1, head.size(), file_) == head.size() &&
                  std::fwrite(buffer_.data(), 1, buffer_.size(), file_) == buffer_.size() &&
                  std::fwrite(tail.data(), 1, tail.size(), file_) == tail.size();
  if (!ok) throw std::runtime_error("cannot write the QP dump '" + path_ + "'");
  ++count_;
}

QpDump ReadQpDump(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw QpDumpError(path + ": cannot open the QP dump");
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  QpDump dump;
  Decoder d(data.data(), data.size());
  std::size_t record = 0;
  std::int64_t last_index = -1;
  auto where = [&]() {
    return path + ": record " + std::to_string(record) + " (the QP after run index " +
           std::to_string(last_index) + ")";
  };
  try {
    const char* magic = d.Bytes(sizeof kMagic, "the header");
    if (std::memcmp(magic, kMagic, sizeof kMagic) != 0)
      throw QpDumpError(path + ": not a QP dump (no SMQPDUMP magic)");
    dump.version = static_cast<int>(d.U32("the header"));
    if (dump.version != static_cast<int>(kVersion))
      throw QpDumpError(path + ": QP dump version " + std::to_string(dump.version) +
                        ", this reader knows version " + std::to_string(kVersion));
    dump.options = DecodeOptions(&d);
    const std::uint32_t n = d.U32("the header");
    dump.description.assign(d.Bytes(n, "the description"), n);
  } catch (const DecodeError& e) {
    throw QpDumpError(path + ": header: " + e.why);
  }
  for (;; ++record) {
    try {
      const char* tag = d.Bytes(4, "the record tag (no footer: the file ends early)");
      if (std::memcmp(tag, kFooterTag, 4) == 0) {
        const std::uint32_t count = d.U32("the footer");
        if (count != record)
          throw DecodeError{"the footer counts " + std::to_string(count) + " records, the file has " +
                            std::to_string(record)};
        if (d.left() != 0) throw DecodeError{"bytes after the footer"};
        break;
      }
      if (std::memcmp(tag, kRecordTag, 4) != 0) throw DecodeError{"no record tag (corrupted)"};
      const std::uint32_t n = d.U32("the record length");
      const char* payload = d.Bytes(n, "the record");
      const std::uint64_t sum = d.U64("the record checksum");
      if (sum != Fnv1a(payload, n)) throw DecodeError{"checksum mismatch (corrupted)"};
      QpRecord r;
      Decoder p(payload, n);
      DecodeRecord(&p, &r);
      last_index = r.index;
      dump.records.push_back(std::move(r));
    } catch (const DecodeError& e) {
      throw QpDumpError(where() + ": " + e.why);
    } catch (const std::invalid_argument& e) {
      throw QpDumpError(where() + ": " + e.what());
    }
  }
  return dump;
}

void WriteQpDump(const std::string& path, const QpDump& dump, int stride,
                 const std::string& description) {
  if (stride < 1) throw std::invalid_argument("WriteQpDump: stride must be ≥ 1");
  QpDumpWriter w(path, dump.options, description);
  for (std::size_t i = 0; i < dump.records.size(); i += stride) w.Write(dump.records[i]);
  w.Close();
}

QpStatus ReplayQp(const QpRecord& record, RiccatiQpSolver* solver, RiccatiQpSolution* solution) {
  const StageQp& qp = record.qp;
  if (static_cast<int>(solution->x.size()) != qp.horizon + 1 || solution->x[0].size() != qp.nx[0] ||
      static_cast<int>(solution->u.size()) != qp.horizon + 1)
    solver->Setup(qp, solution);
  for (int k = 0; k <= qp.horizon; ++k) {
    if (solution->x[k].size() != qp.nx[k] || solution->u[k].size() != qp.nu[k]) {
      solver->Setup(qp, solution);
      break;
    }
  }
  for (int k = 0; k <= qp.horizon; ++k) {
    solution->x[k] = record.start_x[k];
    solution->u[k] = record.start_u[k];
  }
  return solver->Solve(qp, solution);
}

QpAgreement CompareQp(const QpRecord& record, const RiccatiQpSolution& s) {
  QpAgreement a;
  a.status_equal = s.status == record.status;
  a.objective_rel =
      std::abs(s.objective - record.objective) / std::max(1.0, std::abs(record.objective));
  if (!std::isfinite(s.objective) || !std::isfinite(record.objective))
    a.objective_rel = Bits(s.objective) == Bits(record.objective) ? 0.0 : INFINITY;
  for (int k = 0; k <= record.qp.horizon; ++k) {
    if (s.x[k].size() != record.x[k].size() || s.u[k].size() != record.u[k].size()) {
      a.primal_abs = INFINITY;
      return a;
    }
    if (s.x[k].size()) a.primal_abs = std::max(a.primal_abs, (s.x[k] - record.x[k]).lpNorm<Eigen::Infinity>());
    if (s.u[k].size()) a.primal_abs = std::max(a.primal_abs, (s.u[k] - record.u[k]).lpNorm<Eigen::Infinity>());
    if (!s.x[k].allFinite() || !s.u[k].allFinite()) a.primal_abs = INFINITY;
  }
  return a;
}

}  // namespace softmpc
