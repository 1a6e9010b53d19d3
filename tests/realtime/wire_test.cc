// Transport.*: the wire schema (realtime/wire.h) and the ZeroMQ transport (realtime/transport.h).
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "realtime/transport.h"
#include "realtime/wire.h"

namespace softmpc::realtime {
namespace {

WireMeasurement SampleMeasurement() {
  WireMeasurement w;
  w.m.time_s = 1.25;
  for (int i = 0; i < 3; ++i) {
    Eigen::Isometry3d f = Eigen::Isometry3d::Identity();
    f.translation() = Eigen::Vector3d(0.01 * i, -0.02 * i, -0.1 * i);
    f.linear() = Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    w.m.frames.push_back(f);
  }
  w.m.chamber_pressures = Eigen::VectorXd::LinSpaced(6, 1000, 6000);
  w.m.q_true = Eigen::VectorXd::LinSpaced(4, -0.2, 0.3);
  w.m.dq_true = Eigen::VectorXd::LinSpaced(4, 0.5, -0.5);
  w.contacts = 2;
  w.tip_true = Eigen::Vector3d(0.1, 0.0, -0.26);
  return w;
}

Header SampleHeader(std::uint64_t seq, MessageType type = MessageType::kMeasurement) {
  Header h;
  h.type = type;
  h.session = 77;
  h.sequence = seq;
  h.capture_ns = 123456789;
  h.send_ns = 123456999;
  return h;
}

std::vector<std::uint8_t> EncodedCommand(std::uint64_t seq, std::uint32_t session = 77) {
  WireCommand c;
  c.measurement_seq = seq + 100;
  c.flags = kCommandHold;
  c.chamber_pressures = Eigen::VectorXd::LinSpaced(6, 10, 60);
  Header h = SampleHeader(seq, MessageType::kCommand);
  h.session = session;
  std::vector<std::uint8_t> out;
  EncodeCommand(h, c, &out);
  return out;
}

// Rewrites the checksum after an edit, so that the edit itself is what the decoder sees.
void Reseal(std::vector<std::uint8_t>* m) {
  std::memset(m->data() + 40, 0, 4);
  const std::uint32_t crc = Crc32(m->data(), m->size());
  std::memcpy(m->data() + 40, &crc, 4);
}

TEST(Transport, Crc32IsZlibs) {
  const char* text = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const std::uint8_t*>(text), 9), 0xCBF43926u);
  EXPECT_EQ(Crc32(nullptr, 0), 0u);
}

TEST(Transport, MeasurementRoundTripKeepsEveryField) {
  const WireMeasurement w = SampleMeasurement();
  std::vector<std::uint8_t> bytes;
  EncodeMeasurement(SampleHeader(5), w, &bytes);
  EXPECT_EQ(bytes.size(), kHeaderBytes + 8 + 16 + 24 + 8 * (3 * 7 + 6 + 2 * 4));
  EXPECT_EQ(std::memcmp(bytes.data(), "SMPC", 4), 0);
  Header h;
  WireMeasurement back;
  ASSERT_EQ(DecodeMeasurement(bytes.data(), bytes.size(), &h, &back), DecodeStatus::kOk);
  EXPECT_EQ(h.sequence, 5u);
  EXPECT_EQ(h.session, 77u);
  EXPECT_EQ(h.capture_ns, 123456789);
  EXPECT_EQ(h.send_ns, 123456999);
  EXPECT_EQ(back.m.time_s, 1.25);
  EXPECT_EQ(back.contacts, 2);
  EXPECT_EQ(back.tip_true, w.tip_true);
  ASSERT_EQ(back.m.frames.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(back.m.frames[i].translation(), w.m.frames[i].translation());
    EXPECT_TRUE(back.m.frames[i].linear().isApprox(w.m.frames[i].linear(), 1e-14));
  }
  EXPECT_EQ(back.m.chamber_pressures, w.m.chamber_pressures);
  EXPECT_EQ(back.m.q_true, w.m.q_true);
  EXPECT_EQ(back.m.dq_true, w.m.dq_true);
}

TEST(Transport, CommandRoundTrip) {
  const std::vector<std::uint8_t> bytes = EncodedCommand(9);
  Header h;
  WireCommand c;
  ASSERT_EQ(DecodeCommand(bytes.data(), bytes.size(), &h, &c), DecodeStatus::kOk);
  EXPECT_EQ(h.type, MessageType::kCommand);
  EXPECT_EQ(h.sequence, 9u);
  EXPECT_EQ(c.measurement_seq, 109u);
  EXPECT_EQ(c.flags, kCommandHold);
  EXPECT_EQ(c.chamber_pressures, Eigen::VectorXd::LinSpaced(6, 10, 60));
}

TEST(Transport, BadChecksumIsRefusedAndCounted) {
  Receiver rx(MessageType::kCommand);
  Header h;
  WireCommand c;
  std::vector<std::uint8_t> bytes = EncodedCommand(1);
  bytes[kHeaderBytes + 20] ^= 0x04;  // a pressure bit, checksum not updated
  EXPECT_EQ(rx.Accept(bytes.data(), bytes.size(), &h, &c), DecodeStatus::kBadChecksum);
  EXPECT_EQ(rx.counters().bad_checksum, 1);
  EXPECT_EQ(rx.counters().accepted, 0);
  EXPECT_EQ(rx.last_sequence(), 0u);
  // The intact message is still accepted after it.
  const std::vector<std::uint8_t> good = EncodedCommand(1);
  EXPECT_EQ(rx.Accept(good.data(), good.size(), &h, &c), DecodeStatus::kOk);
  EXPECT_EQ(rx.counters().accepted, 1);
  EXPECT_EQ(rx.counters().received, 2);
}

TEST(Transport, OldDuplicatedAndReorderedSequencesAreRefusedAndCounted) {
  Receiver rx(MessageType::kCommand);
  Header h;
  WireCommand c;
  for (std::uint64_t seq : {1, 2, 5}) {
    const auto b = EncodedCommand(seq);
    ASSERT_EQ(rx.Accept(b.data(), b.size(), &h, &c), DecodeStatus::kOk) << seq;
  }
  EXPECT_EQ(rx.counters().gaps, 2);  // 3 and 4 never came
  for (std::uint64_t seq : {5, 4, 1}) {  // a duplicate, a late (reordered) one, an old one
    const auto b = EncodedCommand(seq);
    EXPECT_EQ(rx.Accept(b.data(), b.size(), &h, &c), DecodeStatus::kStale) << seq;
  }
  EXPECT_EQ(rx.counters().stale, 3);
  EXPECT_EQ(rx.counters().accepted, 3);
  EXPECT_EQ(rx.last_sequence(), 5u);
  // A restarted sender (new session) starts its sequence again.
  const auto restarted = EncodedCommand(1, 78);
  EXPECT_EQ(rx.Accept(restarted.data(), restarted.size(), &h, &c), DecodeStatus::kOk);
  EXPECT_EQ(rx.counters().sessions, 2);
}

TEST(Transport, WrongVersionMagicTypeAndLengthAreRefusedAndCounted) {
  Receiver rx(MessageType::kCommand);
  Header h;
  WireCommand c;
  std::vector<std::uint8_t> v = EncodedCommand(1);
  v[4] = 2;  // version 2, with a valid checksum
  Reseal(&v);
  EXPECT_EQ(rx.Accept(v.data(), v.size(), &h, &c), DecodeStatus::kBadVersion);
  std::vector<std::uint8_t> m = EncodedCommand(1);
  m[0] = 'X';
  EXPECT_EQ(rx.Accept(m.data(), m.size(), &h, &c), DecodeStatus::kBadMagic);
  std::vector<std::uint8_t> t = EncodedCommand(1);
  t[6] = 9;
  Reseal(&t);
  EXPECT_EQ(rx.Accept(t.data(), t.size(), &h, &c), DecodeStatus::kBadType);
  std::vector<std::uint8_t> l = EncodedCommand(1);
  l.push_back(0);  // one byte more than the header says
  Reseal(&l);
  EXPECT_EQ(rx.Accept(l.data(), l.size(), &h, &c), DecodeStatus::kBadLength);
  std::vector<std::uint8_t> meas;
  EncodeMeasurement(SampleHeader(1), SampleMeasurement(), &meas);
  EXPECT_EQ(rx.Accept(meas.data(), meas.size(), &h, &c), DecodeStatus::kWrongType);
  EXPECT_EQ(rx.Accept(v.data(), 10, &h, &c), DecodeStatus::kTooShort);
  const WireCounters& k = rx.counters();
  EXPECT_EQ(k.bad_version, 1);
  EXPECT_EQ(k.bad_magic, 1);
  EXPECT_EQ(k.bad_type, 1);
  EXPECT_EQ(k.bad_length, 1);
  EXPECT_EQ(k.wrong_type, 1);
  EXPECT_EQ(k.too_short, 1);
  EXPECT_EQ(k.accepted, 0);
  EXPECT_EQ(k.refused(), 6);
}

// Random bytes, truncations and bit flips of valid messages: nothing crashes, nothing but an
// intact message is accepted, and every message is counted once.
TEST(Transport, FuzzedBytesNeverCrashAndAreNeverAccepted) {
  std::mt19937_64 rng(42);
  Receiver rx_m(MessageType::kMeasurement), rx_c(MessageType::kCommand);
  Header h;
  WireMeasurement wm;
  WireCommand wc;
  std::vector<std::uint8_t> valid_m, valid_c = EncodedCommand(1);
  EncodeMeasurement(SampleHeader(1), SampleMeasurement(), &valid_m);
  long fed = 0;
  for (int i = 0; i < 20000; ++i) {
    std::vector<std::uint8_t> b;
    const int kind = i % 4;
    if (kind == 0) {  // pure noise, sometimes with the right magic and version
      b.resize(rng() % 700);
      for (auto& x : b) x = static_cast<std::uint8_t>(rng());
      if (b.size() >= 6 && (rng() & 1)) {
        std::memcpy(b.data(), "SMPC", 4);
        b[4] = 1;
        b[5] = 0;
        if (b.size() >= kHeaderBytes && (rng() & 1)) Reseal(&b);  // passes the checksum
      }
    } else if (kind == 1) {  // truncated
      b = (rng() & 1) ? valid_m : valid_c;
      b.resize(rng() % b.size());
    } else {  // 1–3 bits flipped
      b = (rng() & 1) ? valid_m : valid_c;
      const int flips = 1 + static_cast<int>(rng() % 3);
      for (int f = 0; f < flips; ++f) b[rng() % b.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
      if (b == valid_m || b == valid_c) continue;  // flips that cancelled
    }
    ++fed;
    const DecodeStatus sm = rx_m.Accept(b.data(), b.size(), &h, &wm);
    const DecodeStatus sc = rx_c.Accept(b.data(), b.size(), &h, &wc);
    if (kind != 0) {
      EXPECT_NE(sm, DecodeStatus::kOk);
      EXPECT_NE(sc, DecodeStatus::kOk);
    }
  }
  EXPECT_EQ(rx_m.counters().received, fed);
  EXPECT_EQ(rx_m.counters().accepted + rx_m.counters().refused(), fed);
  EXPECT_EQ(rx_c.counters().accepted + rx_c.counters().refused(), fed);
  EXPECT_GT(rx_m.counters().bad_checksum, 0);
  EXPECT_GT(rx_m.counters().bad_length + rx_m.counters().bad_type + rx_m.counters().too_short, 0);
}

// Over ZeroMQ on a loopback port the system chose: the endpoint names the port, and a
// message arrives intact (PUB/SUB drops until the subscription is through: send until one
// comes).
TEST(Transport, ZeroMqRoundTripOnAChosenLoopbackPort) {
  Publisher pub("tcp://127.0.0.1:*", true);
  EXPECT_EQ(pub.endpoint().rfind("tcp://127.0.0.1:", 0), 0u);
  EXPECT_EQ(pub.endpoint().find('*'), std::string::npos);
  Subscriber sub(pub.endpoint(), false);
  const std::vector<std::uint8_t> sent = EncodedCommand(3);
  std::vector<std::uint8_t> got;
  bool arrived = false;
  for (int i = 0; i < 500 && !arrived; ++i) {
    pub.Send(sent);
    arrived = sub.Receive(&got, 10'000'000);
  }
  ASSERT_TRUE(arrived);
  EXPECT_EQ(got, sent);
  // Two binds never collide: another "*" gets another port.
  Publisher other("tcp://127.0.0.1:*", true);
  EXPECT_NE(other.endpoint(), pub.endpoint());
}

// Wire faults on the sender: drops and duplicates are counted at both ends, a duplicate is
// never accepted twice, corrupted copies are refused, and nothing arrives out of order.
TEST(Transport, WireFaultsAreCountedAndNeverAppliedTwice) {
  WireFaults f;
  f.drop = 0.1;
  f.duplicate = 0.2;
  f.corrupt = 0.05;
  f.seed = 7;
  Publisher pub("inproc://transport-faults", true, f);
  Subscriber sub("inproc://transport-faults", false);
  // inproc PUB/SUB subscribes asynchronously: the first messages may be lost (counted as
  // nothing received, which the bounds below allow).
  std::vector<std::uint8_t> got;
  Receiver rx(MessageType::kCommand);
  Header h;
  WireCommand c;
  const int n = 1000;
  std::uint64_t last = 0;
  bool ordered = true;
  long received = 0;
  for (int i = 1; i <= n; ++i) {
    pub.Send(EncodedCommand(static_cast<std::uint64_t>(i)));
    while (sub.Receive(&got, i == n ? 50'000'000 : 0)) {
      ++received;
      if (rx.Accept(got.data(), got.size(), &h, &c) == DecodeStatus::kOk) {
        ordered = ordered && h.sequence > last;
        last = h.sequence;
      }
    }
  }
  const SendCounters& s = pub.counters();
  EXPECT_NEAR(static_cast<double>(s.dropped) / n, 0.1, 0.04);
  EXPECT_GT(s.duplicated, 0);
  EXPECT_GT(s.corrupted, 0);
  EXPECT_TRUE(ordered);
  const WireCounters& k = rx.counters();
  EXPECT_EQ(k.received, received);
  // Every duplicate that arrived is refused as stale (corrupted ones as bad checksums).
  EXPECT_LE(k.stale, s.duplicated);
  EXPECT_GT(k.stale, 0);
  EXPECT_GT(k.bad_checksum + k.bad_magic + k.bad_version + k.bad_length + k.bad_type, 0);
  EXPECT_LE(k.accepted, n - s.dropped);
}

}  // namespace
}  // namespace softmpc::realtime
