// The transport: ZeroMQ (cppzmq) PUB/SUB sockets, one per direction. The plant server binds
// both (measurements out, commands in); the controller connects to both. PUB never blocks on a
// slow or absent peer (a message nobody reads is dropped by ZeroMQ, which the sequence numbers
// count as a gap), and ZeroMQ reconnects by itself when a peer restarts. Every socket has
// linger 0, so closing it frees its port at once.
//
// Wire faults (docs/realtime.md "Faults over the wire") are injected on the sending side:
// each message is dropped, duplicated or has one byte flipped with the given probabilities, and
// is held back by `delay_s` before it goes out.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace zmq {
class context_t;
class socket_t;
}  // namespace zmq

namespace softmpc::realtime {

/// CLOCK_MONOTONIC in ns.
std::int64_t MonotonicNs();

struct WireFaults {
  double drop = 0;       ///< probability a message is not sent
  double duplicate = 0;  ///< probability it is sent twice
  double corrupt = 0;    ///< probability one byte of it is flipped
  double delay_s = 0;    ///< every message goes out this late (s)
  std::uint64_t seed = 1;
  bool any() const { return drop > 0 || duplicate > 0 || corrupt > 0 || delay_s > 0; }
  bool IsValid(std::string* why) const;
};

/// What a sender did to its messages (with faults).
struct SendCounters {
  long sent = 0;        ///< messages handed to ZeroMQ (duplicates included)
  long dropped = 0, duplicated = 0, corrupted = 0, delayed = 0;
  long send_failed = 0;  ///< ZeroMQ refused (should not happen with PUB)
};

/// One ZeroMQ context per process.
zmq::context_t& Context();

class Publisher {
 public:
  /// bind: bind to `endpoint` (e.g. tcp://127.0.0.1:* chooses a free port) else connect.
  /// Throws std::runtime_error naming the endpoint and ZeroMQ's reason.
  Publisher(const std::string& endpoint, bool bind, const WireFaults& faults = {});
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;
  /// The endpoint bound or connected (ZMQ_LAST_ENDPOINT: the chosen port for "*").
  const std::string& endpoint() const { return endpoint_; }
  /// Sends one message (through the faults); never blocks.
  void Send(const std::vector<std::uint8_t>& message);
  /// Sends the delayed messages whose time has come (also done by every Send).
  void Flush();
  /// ns until the next delayed message is due (-1: none).
  std::int64_t NextDueIn() const;
  const SendCounters& counters() const { return counters_; }

 private:
  void SendNow(const std::vector<std::uint8_t>& message);
  std::unique_ptr<zmq::socket_t> socket_;
  std::string endpoint_;
  WireFaults faults_;
  std::mt19937_64 rng_;
  struct Delayed {
    std::int64_t due_ns;
    std::vector<std::uint8_t> bytes;
  };
  std::deque<Delayed> delayed_;
  std::vector<std::uint8_t> scratch_;
  SendCounters counters_;
};

class Subscriber {
 public:
  Subscriber(const std::string& endpoint, bool bind);
  ~Subscriber();
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;
  const std::string& endpoint() const { return endpoint_; }
  /// Waits up to timeout_ns (0: do not wait, < 0: for ever) for a message; true and the
  /// message in `out` (its buffer reused) if one came. An interrupted wait (a signal) returns
  /// false.
  bool Receive(std::vector<std::uint8_t>* out, std::int64_t timeout_ns);

 private:
  std::unique_ptr<zmq::socket_t> socket_;
  std::string endpoint_;
};

}  // namespace softmpc::realtime
