// The wire schema between `softmpc serve` (the controller) and `softmpc plant-server` (the plant,
// or a lab's valve and motion-capture drivers): one message per ZeroMQ frame, a fixed binary
// layout, little-endian, no padding (docs/realtime.md "Protocol"; python/softmpc/bridge.py is the
// same layout in Python).
//
// Header (48 bytes):
//   offset size  field
//        0    4  magic        u32 0x43504D53 (the bytes "SMPC")
//        4    2  version      u16 kWireVersion
//        6    2  type         u16 1 = measurement, 2 = command
//        8    4  session      u32 chosen at random by the sender when it starts (a restarted
//                             peer's sequence starts again: a new session resets the receiver)
//       12    4  payload_len  u32 bytes after the header (must be the type's size exactly)
//       16    8  sequence     u64 1, 2, 3, … per sender and session
//       24    8  capture_ns   i64 CLOCK_MONOTONIC (ns) when the measurement was taken; in a
//                             command, the capture time of the measurement it answers
//       32    8  send_ns      i64 CLOCK_MONOTONIC (ns) when the message was sent
//       40    4  crc32        u32 CRC-32 (IEEE 802.3, zlib's crc32) of the whole message with
//                             this field set to 0
//       44    4  reserved     u32 0
// Measurement payload (type 1):
//    f64 plant_time_s; u32 n_frames, n_chambers, n_q, contacts; f64 tip_true[3] (the true tip,
//    m, NaN if the plant has none: for logs only); n_frames × f64[7] (x, y, z m; qw, qx, qy,
//    qz); n_chambers × f64 pressures (Pa); n_q × f64 q_true (rad); n_q × f64 dq_true (rad/s).
// Command payload (type 2):
//    u64 measurement_seq (the measurement it was computed from, 0 if none); u32 flags
//    (bit 0: hold, the controller's watchdog holds its last command); u32 n_chambers;
//    n_chambers × f64 chamber pressures (Pa).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "plants/plant.h"

namespace softmpc::realtime {

inline constexpr std::uint32_t kWireMagic = 0x43504D53;  // "SMPC" little-endian
inline constexpr std::uint16_t kWireVersion = 1;
inline constexpr std::size_t kHeaderBytes = 48;
inline constexpr std::size_t kMaxMessageBytes = 1 << 16;
inline constexpr int kMaxFrames = 64, kMaxChambers = 64, kMaxQ = 256;

enum class MessageType : std::uint16_t { kMeasurement = 1, kCommand = 2 };

inline constexpr std::uint32_t kCommandHold = 1u;

struct Header {
  std::uint16_t version = kWireVersion;
  MessageType type = MessageType::kMeasurement;
  std::uint32_t session = 0;
  std::uint64_t sequence = 0;
  std::int64_t capture_ns = 0;
  std::int64_t send_ns = 0;
};

/// A measurement as it travels: the plant's Measurement plus what the logs need.
struct WireMeasurement {
  Measurement m;  ///< time_s is the plant's time (s)
  int contacts = 0;
  Eigen::Vector3d tip_true = Eigen::Vector3d::Constant(NAN);
};

struct WireCommand {
  std::uint64_t measurement_seq = 0;
  std::uint32_t flags = 0;
  Eigen::VectorXd chamber_pressures;  ///< Pa
};

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), as zlib's crc32(0, data, n).
std::uint32_t Crc32(const std::uint8_t* data, std::size_t n);

/// Encoders write the whole message into `out` (resized; no allocation once it has the size).
void EncodeMeasurement(const Header& h, const WireMeasurement& m, std::vector<std::uint8_t>* out);
void EncodeCommand(const Header& h, const WireCommand& c, std::vector<std::uint8_t>* out);

enum class DecodeStatus {
  kOk,
  kTooShort,      ///< shorter than the header
  kBadMagic,
  kBadVersion,
  kBadChecksum,
  kBadType,
  kBadLength,     ///< payload length not the type's, or counts out of range
  kWrongType,     ///< a valid message of the other type than the receiver expects
  kStale,         ///< sequence not newer than the last accepted (duplicate, reordered, old)
};
const char* ToString(DecodeStatus s);

/// Parses the header and checks magic, version, checksum, type and length (not the sequence).
DecodeStatus DecodeHeader(const std::uint8_t* data, std::size_t n, Header* h);
/// Header and payload; `out` keeps its buffers (no allocation when the sizes repeat).
DecodeStatus DecodeMeasurement(const std::uint8_t* data, std::size_t n, Header* h,
                               WireMeasurement* out);
DecodeStatus DecodeCommand(const std::uint8_t* data, std::size_t n, Header* h, WireCommand* out);

/// What a receiver saw. A message is counted once, in `accepted` or in one refusal.
struct WireCounters {
  long received = 0;
  long accepted = 0;
  long too_short = 0, bad_magic = 0, bad_version = 0, bad_checksum = 0, bad_type = 0,
       bad_length = 0, wrong_type = 0;
  long stale = 0;         ///< duplicated, reordered or old (sequence not newer)
  long gaps = 0;          ///< sequence numbers skipped between accepted messages (drops)
  long sessions = 0;      ///< sender sessions seen (1 + restarts)
  long refused() const {
    return too_short + bad_magic + bad_version + bad_checksum + bad_type + bad_length +
           wrong_type + stale;
  }
  void Count(DecodeStatus s);
};

/// The receiving end of one stream: decodes, refuses what is malformed or not newer than the
/// last accepted message of the sender's session, and counts. Never applies a message twice or
/// out of order; never throws on any input.
class Receiver {
 public:
  explicit Receiver(MessageType expected) : expected_(expected) {}
  /// Decodes into `m` / `c` (must match the expected type); on kOk the message is newer than
  /// every one accepted before from its session. On a refusal `m` / `c` may have been written
  /// over: decode into a scratch object and keep the last accepted one elsewhere (swap on kOk).
  DecodeStatus Accept(const std::uint8_t* data, std::size_t n, Header* h, WireMeasurement* m);
  DecodeStatus Accept(const std::uint8_t* data, std::size_t n, Header* h, WireCommand* c);
  const WireCounters& counters() const { return counters_; }
  std::uint64_t last_sequence() const { return last_seq_; }

 private:
  DecodeStatus Gate(DecodeStatus st, const Header& h);
  MessageType expected_;
  WireCounters counters_;
  bool have_session_ = false;
  std::uint32_t session_ = 0;
  std::uint64_t last_seq_ = 0;
};

/// A random session id (never 0).
std::uint32_t NewSession();

}  // namespace softmpc::realtime
