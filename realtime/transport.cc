#include "realtime/transport.h"

#include <fmt/core.h>
#include <time.h>

#include <cmath>
#include <stdexcept>
#include <zmq.hpp>

namespace softmpc::realtime {

std::int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool WireFaults::IsValid(std::string* why) const {
  for (const auto& [name, p] : {std::pair{"drop", drop}, std::pair{"duplicate", duplicate},
                                std::pair{"corrupt", corrupt}}) {
    if (!(p >= 0 && p <= 1)) {
      *why = fmt::format("{} must be a probability in [0, 1], got {}", name, p);
      return false;
    }
  }
  if (!(delay_s >= 0 && delay_s <= 10)) {
    *why = fmt::format("delay_s must be in [0, 10] s, got {}", delay_s);
    return false;
  }
  return true;
}

zmq::context_t& Context() {
  static zmq::context_t context(1);
  return context;
}

namespace {

std::string Attach(zmq::socket_t& s, const std::string& endpoint, bool bind) {
  s.set(zmq::sockopt::linger, 0);
  try {
    if (bind) {
      s.bind(endpoint);
    } else {
      s.connect(endpoint);
    }
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(
        fmt::format("cannot {} {}: {}", bind ? "bind" : "connect to", endpoint, e.what()));
  }
  return bind ? s.get(zmq::sockopt::last_endpoint) : endpoint;
}

}  // namespace

Publisher::Publisher(const std::string& endpoint, bool bind, const WireFaults& faults)
    : socket_(std::make_unique<zmq::socket_t>(Context(), zmq::socket_type::pub)),
      faults_(faults),
      rng_(faults.seed) {
  std::string why;
  if (!faults.IsValid(&why)) throw std::invalid_argument("wire faults: " + why);
  socket_->set(zmq::sockopt::sndhwm, 100);
  endpoint_ = Attach(*socket_, endpoint, bind);
}

Publisher::~Publisher() = default;

void Publisher::SendNow(const std::vector<std::uint8_t>& message) {
  try {
    const auto r = socket_->send(zmq::const_buffer(message.data(), message.size()),
                                 zmq::send_flags::dontwait);
    if (r) {
      ++counters_.sent;
    } else {
      ++counters_.send_failed;
    }
  } catch (const zmq::error_t&) {
    ++counters_.send_failed;
  }
}

void Publisher::Send(const std::vector<std::uint8_t>& message) {
  Flush();
  if (!faults_.any()) {
    SendNow(message);
    return;
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (u(rng_) < faults_.drop) {
    ++counters_.dropped;
    return;
  }
  const std::vector<std::uint8_t>* out = &message;
  if (faults_.corrupt > 0 && u(rng_) < faults_.corrupt && !message.empty()) {
    scratch_ = message;
    std::uniform_int_distribution<std::size_t> at(0, message.size() - 1);
    scratch_[at(rng_)] ^= static_cast<std::uint8_t>(1u << (rng_() % 8));
    out = &scratch_;
    ++counters_.corrupted;
  }
  const int copies = (faults_.duplicate > 0 && u(rng_) < faults_.duplicate) ? 2 : 1;
  if (copies == 2) ++counters_.duplicated;
  for (int i = 0; i < copies; ++i) {
    if (faults_.delay_s > 0) {
      delayed_.push_back({MonotonicNs() + static_cast<std::int64_t>(faults_.delay_s * 1e9), *out});
      ++counters_.delayed;
    } else {
      SendNow(*out);
    }
  }
}

void Publisher::Flush() {
  const std::int64_t now = MonotonicNs();
  while (!delayed_.empty() && delayed_.front().due_ns <= now) {
    SendNow(delayed_.front().bytes);
    delayed_.pop_front();
  }
}

std::int64_t Publisher::NextDueIn() const {
  if (delayed_.empty()) return -1;
  return std::max<std::int64_t>(0, delayed_.front().due_ns - MonotonicNs());
}

Subscriber::Subscriber(const std::string& endpoint, bool bind)
    : socket_(std::make_unique<zmq::socket_t>(Context(), zmq::socket_type::sub)) {
  socket_->set(zmq::sockopt::subscribe, "");
  socket_->set(zmq::sockopt::rcvhwm, 1000);
  endpoint_ = Attach(*socket_, endpoint, bind);
}

Subscriber::~Subscriber() = default;

bool Subscriber::Receive(std::vector<std::uint8_t>* out, std::int64_t timeout_ns) {
  try {
    if (timeout_ns != 0) {
      zmq::pollitem_t item{socket_->handle(), 0, ZMQ_POLLIN, 0};
      const long ms = timeout_ns < 0 ? -1 : static_cast<long>((timeout_ns + 999'999) / 1'000'000);
      if (zmq::poll(&item, 1, std::chrono::milliseconds(ms)) <= 0) return false;
    }
    zmq::message_t msg;
    const auto r = socket_->recv(msg, zmq::recv_flags::dontwait);
    if (!r) return false;
    const auto* p = static_cast<const std::uint8_t*>(msg.data());
    out->assign(p, p + msg.size());
    return true;
  } catch (const zmq::error_t&) {
    return false;  // EINTR (a signal) or a closed context
  }
}

}  // namespace softmpc::realtime
