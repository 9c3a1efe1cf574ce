#include "robocut/sim/rtde_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/rt/periodic_timer.hpp"
#include "robocut/rt/rt_thread.hpp"

namespace robocut::sim {

namespace rtde = ur::rtde;
using rtde::FieldType;

namespace {

struct Conn {
  int fd = -1;
  rtde::Reassembler rx;
  common::TimeNs blocked_since = 0;
  bool dead = false;
  RtdeServerProtocol::Connection st;
};

void set_nonblocking(int fd) { ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL, 0) | O_NONBLOCK); }

}  // namespace

void RtdeServerProtocol::release(const Connection& c) {
  for (auto it = owner_.begin(); it != owner_.end();) {
    it = it->second == c.id ? owner_.erase(it) : std::next(it);
  }
}

template <class Lookup>
bool RtdeServerProtocol::recipe(std::string_view names, Lookup lookup, std::vector<Field>& fields,
                                std::string& types) const {
  bool valid = true;
  for (const auto& n : rtde::split_names(names)) {
    FieldType t = FieldType::kNotFound;
    if (!lookup(n, t)) valid = false;
    fields.push_back({std::string(n), t});
    if (!types.empty()) types += ',';
    types += rtde::field_type_name(t);
  }
  // The whole data package must fit one package (a controller refuses larger recipes; the bytes
  // would not fit the 16-bit size either).
  std::size_t bytes = 0;
  for (const auto& fld : fields) bytes += rtde::field_size(fld.type);
  return valid && bytes + rtde::kHeaderSize + 1 <= rtde::kMaxPackage;
}

void RtdeServerProtocol::handle(Connection& c, const rtde::Package& p) {
  auto queue = [&](std::size_t n) { c.tx.insert(c.tx.end(), out_, out_ + n); };
  switch (p.type) {
    case rtde::Type::kRequestProtocolVersion: {
      std::uint16_t v = 0;
      const bool ok = rtde::decode_request_protocol_version(p, v) && (v == 1 || v == 2);
      queue(rtde::encode_accepted(p.type, ok, out_));
      break;
    }
    case rtde::Type::kGetUrcontrolVersion:
      queue(rtde::encode_urcontrol_version(opt_.version, out_));
      break;
    case rtde::Type::kSetupOutputs: {
      double f = 0;
      std::string_view names;
      if (!rtde::decode_setup_outputs_request(p, f, names)) {
        ++malformed_;
        break;
      }
      std::vector<Field> fields;
      std::string types;
      bool valid = recipe(
          names,
          [&](std::string_view n, FieldType& t) {
            if (backend_.output_type(n, t)) return true;
            t = FieldType::kNotFound;
            return false;
          },
          fields, types);
      valid = valid && f > 0 && f <= 500 && !fields.empty();
      if (valid) {
        c.outputs = fields;
        c.divisor = std::max(1, static_cast<int>(std::floor(500.0 / f)));
      }
      queue(rtde::encode_setup_reply(p.type, valid ? 1 : 0, types, out_));
      break;
    }
    case rtde::Type::kSetupInputs: {
      const std::string_view names(reinterpret_cast<const char*>(p.payload.data()),
                                   p.payload.size());
      std::vector<Field> fields;
      std::string types;
      const bool valid = recipe(
          names,
          [&](std::string_view n, FieldType& t) {
            if (!backend_.input_type(n, t)) {
              t = FieldType::kNotFound;
              return false;
            }
            if (auto it = owner_.find(n); it != owner_.end() && it->second != c.id) {
              t = FieldType::kInUse;
              return false;
            }
            return true;
          },
          fields, types);
      std::uint8_t id = 0;
      if (valid && !fields.empty() && c.input_recipes.size() < 255) {
        c.input_recipes.push_back(fields);
        id = static_cast<std::uint8_t>(c.input_recipes.size());
        for (const auto& fld : fields) owner_[fld.name] = c.id;
      }
      queue(rtde::encode_setup_reply(p.type, id, types, out_));
      break;
    }
    case rtde::Type::kStart: {
      const bool ok = !c.outputs.empty();  // the controller needs an output recipe to sync
      c.started = ok;
      queue(rtde::encode_accepted(p.type, ok, out_));
      break;
    }
    case rtde::Type::kPause:
      c.started = false;
      queue(rtde::encode_accepted(p.type, true, out_));
      break;
    case rtde::Type::kDataPackage: {
      if (p.payload.empty() || p.payload[0] == 0 || p.payload[0] > c.input_recipes.size()) {
        ++malformed_;
        break;
      }
      const auto& rec = c.input_recipes[p.payload[0] - 1];
      std::size_t need = 0;
      for (const auto& fld : rec) need += rtde::field_size(fld.type);
      if (p.payload.size() != need + 1) {
        ++malformed_;
        break;
      }
      std::size_t off = 1;
      for (const auto& fld : rec) {
        backend_.input_value(fld.name, p.payload.data() + off);
        off += rtde::field_size(fld.type);
      }
      ++inputs_;
      inputs_seen_ = true;
      break;
    }
    case rtde::Type::kTextMessage:
      break;  // logged by a real controller; nothing to do here
  }
}

bool RtdeServerProtocol::emit_data(Connection& c, std::uint64_t cycle, double t_s) {
  if (!c.started || cycle % static_cast<std::uint64_t>(c.divisor) != 0) return false;
  std::uint8_t data[rtde::kMaxPackage];
  std::size_t off = 0;
  for (const auto& f : c.outputs) {
    if (f.name == "timestamp") {
      rtde::put_f64(data + off, t_s);
    } else {
      backend_.output_value(f.name, data + off);
    }
    off += rtde::field_size(f.type);
  }
  const std::size_t n = rtde::encode_data_package(1, {data, off}, out_);
  c.tx.insert(c.tx.end(), out_, out_ + n);
  return true;
}

RtdeServer::RtdeServer(RtdeServerOptions opt, RtdeBackend& backend)
    : opt_(opt), backend_(backend) {}
RtdeServer::~RtdeServer() { stop(); }

void RtdeServer::start() {
  if (running_.load()) return;
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw IoError("cannot create the RTDE server socket: " + errno_text(errno));
  int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(opt_.port));
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::listen(listen_fd_, 16) != 0) {
    const int e = errno;
    ::close(listen_fd_);
    listen_fd_ = -1;
    throw IoError("cannot listen for RTDE on 127.0.0.1:" + std::to_string(opt_.port) + ": " +
                  errno_text(e) +
                  (e == EADDRINUSE ? " (another simulator or URSim? use --rtde-port 0)" : ""));
  }
  socklen_t l = sizeof a;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &l);
  port_ = ntohs(a.sin_port);
  set_nonblocking(listen_fd_);
  running_ = true;
  th_ = std::thread([this] { run(); });
}

void RtdeServer::stop() {
  if (!running_.exchange(false)) return;
  if (th_.joinable()) th_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
}

RtdeServerStats RtdeServer::stats() const {
  return {connections_.load(), closed_.load(), sent_.load(),
          inputs_.load(),      cycles_.load(), malformed_.load()};
}

void RtdeServer::run() {
  pthread_setname_np(pthread_self(), "sim-rtde");
  if (opt_.rt_priority > 0) {
    // Stands in for real-time hardware: SCHED_FIFO when it can be had, else as it is.
    rt::RtThreadSpec spec{"sim-rtde", opt_.rt_priority, -1, false, 0, rt::RtPolicy::kBestEffort};
    realtime_.store(rt::configure_current_thread(spec).fifo ? 1 : 0);
  }
  common::MonotonicClock clock;
  rt::PeriodicTimer timer(clock, 2'000'000);  // the e-Series 500 Hz cycle
  timer.start();
  std::vector<std::unique_ptr<Conn>> conns;
  RtdeServerProtocol proto(opt_, backend_);
  std::uint64_t cycle = 0, stream_errors = 0;
  auto kill = [&](Conn& c) {
    if (c.dead) return;
    c.dead = true;
    ::close(c.fd);
    proto.release(c.st);
  };

  while (running_.load(std::memory_order_acquire)) {
    // Accept.
    for (;;) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) break;
      int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &opt_.send_buffer, sizeof opt_.send_buffer);
      auto c = std::make_unique<Conn>();
      c->fd = fd;
      c->st = proto.open();
      conns.push_back(std::move(c));
      ++connections_;
    }
    if (drop_.exchange(false)) {
      for (auto& c : conns) kill(*c);
    }
    // Read and handle.
    for (auto& cp : conns) {
      Conn& c = *cp;
      if (c.dead) continue;
      bool closed = false;
      for (;;) {
        auto area = c.rx.write_area();
        const ssize_t n = ::recv(c.fd, area.data(), area.size(), 0);
        if (n > 0) {
          c.rx.commit(static_cast<std::size_t>(n));
          continue;
        }
        closed = n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
        break;
      }
      // What arrived before the client closed still counts (its last stop, for one).
      rtde::Package p;
      rtde::Reassembler::Error err;
      while (!c.dead && c.rx.next(p, err)) proto.handle(c.st, p);
      if (err != rtde::Reassembler::Error::kNone) {
        ++stream_errors;
        kill(c);  // a broken stream cannot be resynchronised
      }
      if (closed) kill(c);
    }
    // One controller cycle.
    ++cycle;
    ++cycles_;
    const double t = static_cast<double>(cycle) * 0.002;
    backend_.cycle(t, proto.take_inputs_seen());
    malformed_.store(proto.malformed() + stream_errors);
    inputs_.store(proto.inputs());
    const bool skip = skip_.load() > 0;
    if (skip) skip_.fetch_sub(1);
    for (auto& cp : conns) {
      Conn& c = *cp;
      if (c.dead || skip) continue;
      if (proto.emit_data(c.st, cycle, t)) ++sent_;
    }
    // Write; a client that does not read is closed, as the controller does.
    const common::TimeNs now = clock.now_ns();
    for (auto& cp : conns) {
      Conn& c = *cp;
      auto& tx = c.st.tx;
      if (c.dead || tx.empty()) continue;
      const ssize_t n = ::send(c.fd, tx.data(), tx.size(), MSG_NOSIGNAL);
      if (n > 0) tx.erase(tx.begin(), tx.begin() + n);
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        kill(c);
        continue;
      }
      if (!tx.empty()) {
        if (c.blocked_since == 0) c.blocked_since = now;
        if (now - c.blocked_since >
                static_cast<common::TimeNs>(opt_.stall_close_ms) * common::kNsPerMs ||
            tx.size() > 4 * 1024 * 1024) {
          kill(c);
          ++closed_;  // counted once the socket is closed, so a reader of the stat sees the close
        }
      } else {
        c.blocked_since = 0;
      }
    }
    std::erase_if(conns, [](const auto& c) { return c->dead; });
    timer.rt_wait_next();
  }
  for (auto& c : conns) kill(*c);
}

}  // namespace robocut::sim
