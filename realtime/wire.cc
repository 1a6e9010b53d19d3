#include "realtime/wire.h"

#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <random>

namespace softmpc::realtime {

static_assert(std::endian::native == std::endian::little,
              "the wire layout is little-endian; this build assumes a little-endian host");

namespace {

constexpr std::array<std::uint32_t, 256> MakeCrcTable() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = MakeCrcTable();

constexpr std::size_t kCrcOffset = 40;
constexpr std::size_t kMeasurementFixed = 8 + 4 * 4 + 3 * 8;  // time, counts, tip_true
constexpr std::size_t kCommandFixed = 8 + 4 + 4;

template <typename T>
void Put(std::uint8_t* p, std::size_t at, T v) {
  std::memcpy(p + at, &v, sizeof(T));
}
template <typename T>
T Get(const std::uint8_t* p, std::size_t at) {
  T v;
  std::memcpy(&v, p + at, sizeof(T));
  return v;
}

void PutHeader(const Header& h, MessageType type, std::size_t payload, std::uint8_t* p) {
  Put<std::uint32_t>(p, 0, kWireMagic);
  Put<std::uint16_t>(p, 4, h.version);
  Put<std::uint16_t>(p, 6, static_cast<std::uint16_t>(type));
  Put<std::uint32_t>(p, 8, h.session);
  Put<std::uint32_t>(p, 12, static_cast<std::uint32_t>(payload));
  Put<std::uint64_t>(p, 16, h.sequence);
  Put<std::int64_t>(p, 24, h.capture_ns);
  Put<std::int64_t>(p, 32, h.send_ns);
  Put<std::uint32_t>(p, 40, 0);
  Put<std::uint32_t>(p, 44, 0);
}

void Seal(std::vector<std::uint8_t>* out) {
  Put<std::uint32_t>(out->data(), kCrcOffset, Crc32(out->data(), out->size()));
}

std::size_t MeasurementPayload(int frames, int chambers, int nq) {
  return kMeasurementFixed + 8 * (7 * static_cast<std::size_t>(frames) + chambers + 2 * nq);
}

}  // namespace

std::uint32_t Crc32(const std::uint8_t* data, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = kCrcTable[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void EncodeMeasurement(const Header& h, const WireMeasurement& w, std::vector<std::uint8_t>* out) {
  const Measurement& m = w.m;
  const int nf = static_cast<int>(m.frames.size());
  const int nc = static_cast<int>(m.chamber_pressures.size());
  const int nq = static_cast<int>(m.q_true.size());
  const bool has_dq = m.dq_true.size() == nq;
  const std::size_t payload = MeasurementPayload(nf, nc, nq);
  out->resize(kHeaderBytes + payload);
  std::uint8_t* p = out->data();
  PutHeader(h, MessageType::kMeasurement, payload, p);
  std::size_t at = kHeaderBytes;
  Put<double>(p, at, m.time_s);
  Put<std::uint32_t>(p, at + 8, static_cast<std::uint32_t>(nf));
  Put<std::uint32_t>(p, at + 12, static_cast<std::uint32_t>(nc));
  Put<std::uint32_t>(p, at + 16, static_cast<std::uint32_t>(nq));
  Put<std::uint32_t>(p, at + 20, static_cast<std::uint32_t>(w.contacts));
  at += 24;
  for (int i = 0; i < 3; ++i, at += 8) Put<double>(p, at, w.tip_true[i]);
  for (const auto& f : m.frames) {
    const Eigen::Vector3d t = f.translation();
    const Eigen::Quaterniond q(f.rotation());
    const double v[7] = {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()};
    std::memcpy(p + at, v, sizeof v);
    at += sizeof v;
  }
  for (int i = 0; i < nc; ++i, at += 8) Put<double>(p, at, m.chamber_pressures[i]);
  for (int i = 0; i < nq; ++i, at += 8) Put<double>(p, at, m.q_true[i]);
  for (int i = 0; i < nq; ++i, at += 8) Put<double>(p, at, has_dq ? m.dq_true[i] : 0.0);
  Seal(out);
}

void EncodeCommand(const Header& h, const WireCommand& c, std::vector<std::uint8_t>* out) {
  const int nc = static_cast<int>(c.chamber_pressures.size());
  const std::size_t payload = kCommandFixed + 8 * static_cast<std::size_t>(nc);
  out->resize(kHeaderBytes + payload);
  std::uint8_t* p = out->data();
  PutHeader(h, MessageType::kCommand, payload, p);
  std::size_t at = kHeaderBytes;
  Put<std::uint64_t>(p, at, c.measurement_seq);
  Put<std::uint32_t>(p, at + 8, c.flags);
  Put<std::uint32_t>(p, at + 12, static_cast<std::uint32_t>(nc));
  at += 16;
  for (int i = 0; i < nc; ++i, at += 8) Put<double>(p, at, c.chamber_pressures[i]);
  Seal(out);
}

const char* ToString(DecodeStatus s) {
  switch (s) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kTooShort: return "too_short";
    case DecodeStatus::kBadMagic: return "bad_magic";
    case DecodeStatus::kBadVersion: return "bad_version";
    case DecodeStatus::kBadChecksum: return "bad_checksum";
    case DecodeStatus::kBadType: return "bad_type";
    case DecodeStatus::kBadLength: return "bad_length";
    case DecodeStatus::kWrongType: return "wrong_type";
    case DecodeStatus::kStale: return "stale";
  }
  return "unknown";
}

DecodeStatus DecodeHeader(const std::uint8_t* data, std::size_t n, Header* h) {
  if (data == nullptr || n < kHeaderBytes) return DecodeStatus::kTooShort;
  if (Get<std::uint32_t>(data, 0) != kWireMagic) return DecodeStatus::kBadMagic;
  h->version = Get<std::uint16_t>(data, 4);
  if (h->version != kWireVersion) return DecodeStatus::kBadVersion;
  if (n > kMaxMessageBytes) return DecodeStatus::kBadLength;
  // The checksum over the message with its crc field as 0, without copying it.
  const std::uint32_t given = Get<std::uint32_t>(data, kCrcOffset);
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t b = (i >= kCrcOffset && i < kCrcOffset + 4) ? 0 : data[i];
    c = kCrcTable[(c ^ b) & 0xFFu] ^ (c >> 8);
  }
  if ((c ^ 0xFFFFFFFFu) != given) return DecodeStatus::kBadChecksum;
  const std::uint16_t type = Get<std::uint16_t>(data, 6);
  if (type != static_cast<std::uint16_t>(MessageType::kMeasurement) &&
      type != static_cast<std::uint16_t>(MessageType::kCommand))
    return DecodeStatus::kBadType;
  h->type = static_cast<MessageType>(type);
  h->session = Get<std::uint32_t>(data, 8);
  if (Get<std::uint32_t>(data, 12) != n - kHeaderBytes) return DecodeStatus::kBadLength;
  h->sequence = Get<std::uint64_t>(data, 16);
  h->capture_ns = Get<std::int64_t>(data, 24);
  h->send_ns = Get<std::int64_t>(data, 32);
  return DecodeStatus::kOk;
}

DecodeStatus DecodeMeasurement(const std::uint8_t* data, std::size_t n, Header* h,
                               WireMeasurement* w) {
  DecodeStatus st = DecodeHeader(data, n, h);
  if (st != DecodeStatus::kOk) return st;
  if (h->type != MessageType::kMeasurement) return DecodeStatus::kWrongType;
  const std::size_t payload = n - kHeaderBytes;
  if (payload < kMeasurementFixed) return DecodeStatus::kBadLength;
  std::size_t at = kHeaderBytes;
  const std::uint32_t nf = Get<std::uint32_t>(data, at + 8);
  const std::uint32_t nc = Get<std::uint32_t>(data, at + 12);
  const std::uint32_t nq = Get<std::uint32_t>(data, at + 16);
  if (nf > kMaxFrames || nc > kMaxChambers || nq > kMaxQ) return DecodeStatus::kBadLength;
  if (payload != MeasurementPayload(static_cast<int>(nf), static_cast<int>(nc),
                                    static_cast<int>(nq)))
    return DecodeStatus::kBadLength;
  Measurement& m = w->m;
  m.time_s = Get<double>(data, at);
  w->contacts = static_cast<int>(Get<std::uint32_t>(data, at + 20));
  at += 24;
  for (int i = 0; i < 3; ++i, at += 8) w->tip_true[i] = Get<double>(data, at);
  m.frames.resize(nf);
  for (auto& f : m.frames) {
    double v[7];
    std::memcpy(v, data + at, sizeof v);
    at += sizeof v;
    Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    const double norm = q.norm();
    if (std::isfinite(norm) && norm > 0) {
      q.coeffs() /= norm;
    } else {
      q = Eigen::Quaterniond(NAN, NAN, NAN, NAN);  // a non-finite frame stays non-finite
    }
    f.setIdentity();
    f.linear() = q.toRotationMatrix();
    f.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  m.chamber_pressures.resize(nc);
  for (std::uint32_t i = 0; i < nc; ++i, at += 8) m.chamber_pressures[i] = Get<double>(data, at);
  m.q_true.resize(nq);
  m.dq_true.resize(nq);
  for (std::uint32_t i = 0; i < nq; ++i, at += 8) m.q_true[i] = Get<double>(data, at);
  for (std::uint32_t i = 0; i < nq; ++i, at += 8) m.dq_true[i] = Get<double>(data, at);
  return DecodeStatus::kOk;
}

DecodeStatus DecodeCommand(const std::uint8_t* data, std::size_t n, Header* h, WireCommand* c) {
  DecodeStatus st = DecodeHeader(data, n, h);
  if (st != DecodeStatus::kOk) return st;
  if (h->type != MessageType::kCommand) return DecodeStatus::kWrongType;
  const std::size_t payload = n - kHeaderBytes;
  if (payload < kCommandFixed) return DecodeStatus::kBadLength;
  const std::size_t at = kHeaderBytes;
  const std::uint32_t nc = Get<std::uint32_t>(data, at + 12);
  if (nc > kMaxChambers || payload != kCommandFixed + 8 * static_cast<std::size_t>(nc))
    return DecodeStatus::kBadLength;
  c->measurement_seq = Get<std::uint64_t>(data, at);
  c->flags = Get<std::uint32_t>(data, at + 8);
  c->chamber_pressures.resize(nc);
  for (std::uint32_t i = 0; i < nc; ++i)
    c->chamber_pressures[i] = Get<double>(data, at + 16 + 8 * i);
  return DecodeStatus::kOk;
}

void WireCounters::Count(DecodeStatus s) {
  switch (s) {
    case DecodeStatus::kOk: ++accepted; break;
    case DecodeStatus::kTooShort: ++too_short; break;
    case DecodeStatus::kBadMagic: ++bad_magic; break;
    case DecodeStatus::kBadVersion: ++bad_version; break;
    case DecodeStatus::kBadChecksum: ++bad_checksum; break;
    case DecodeStatus::kBadType: ++bad_type; break;
    case DecodeStatus::kBadLength: ++bad_length; break;
    case DecodeStatus::kWrongType: ++wrong_type; break;
    case DecodeStatus::kStale: ++stale; break;
  }
}

DecodeStatus Receiver::Gate(DecodeStatus st, const Header& h) {
  ++counters_.received;
  if (st == DecodeStatus::kOk) {
    if (!have_session_ || h.session != session_) {
      // A new sender (or one restarted): its sequence starts again.
      have_session_ = true;
      session_ = h.session;
      last_seq_ = 0;
      ++counters_.sessions;
    }
    if (h.sequence <= last_seq_) {
      st = DecodeStatus::kStale;
    } else {
      if (last_seq_ > 0) counters_.gaps += static_cast<long>(h.sequence - last_seq_ - 1);
      last_seq_ = h.sequence;
    }
  }
  counters_.Count(st);
  return st;
}

DecodeStatus Receiver::Accept(const std::uint8_t* data, std::size_t n, Header* h,
                              WireMeasurement* m) {
  if (expected_ != MessageType::kMeasurement) return Gate(DecodeStatus::kWrongType, *h);
  // Decode into a scratch copy first would allocate; the payload is only trusted on kOk.
  return Gate(DecodeMeasurement(data, n, h, m), *h);
}

DecodeStatus Receiver::Accept(const std::uint8_t* data, std::size_t n, Header* h, WireCommand* c) {
  if (expected_ != MessageType::kCommand) return Gate(DecodeStatus::kWrongType, *h);
  return Gate(DecodeCommand(data, n, h, c), *h);
}

std::uint32_t NewSession() {
  std::random_device rd;
  std::uint32_t s = 0;
  while (s == 0) s = rd();
  return s;
}

}  // namespace softmpc::realtime
