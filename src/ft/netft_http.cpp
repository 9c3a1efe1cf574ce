#include "robocut/ft/netft_http.hpp"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>

#include "robocut/common/error.hpp"

namespace robocut::ft {

namespace {

std::string lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

/// Text of the first <tag>...</tag>, trimmed; `found` false when absent.
std::string element(std::string_view xml, std::string_view tag, bool& found) {
  const std::string open = "<" + std::string(tag) + ">";
  const std::string close = "</" + std::string(tag) + ">";
  const auto a = xml.find(open);
  found = false;
  if (a == std::string_view::npos) return "";
  const auto b = xml.find(close, a + open.size());
  if (b == std::string_view::npos) return "";
  found = true;
  std::string_view v = xml.substr(a + open.size(), b - a - open.size());
  while (!v.empty() && std::isspace(static_cast<unsigned char>(v.front()))) v.remove_prefix(1);
  while (!v.empty() && std::isspace(static_cast<unsigned char>(v.back()))) v.remove_suffix(1);
  return std::string(v);
}

double positive(std::string_view xml, std::string_view tag) {
  bool found = false;
  const std::string v = element(xml, tag, found);
  if (!found) throw FormatError("netftapi2.xml has no <" + std::string(tag) + ">");
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || end == nullptr || *end != '\0' || !std::isfinite(d) || d <= 0) {
    throw FormatError("netftapi2.xml <" + std::string(tag) + "> = '" + v +
                      "' is not a positive number");
  }
  return d;
}

}  // namespace

double force_unit_si(std::string_view unit) {
  const std::string u = lower(unit);
  if (u == "n") return 1.0;
  if (u == "kn") return 1000.0;
  if (u == "lbf" || u == "lb") return 4.4482216152605;
  if (u == "kgf" || u == "kg") return 9.80665;
  throw FormatError("force unit '" + std::string(unit) +
                    "' is not one robocut knows (N, kN, lbf, kgf)");
}

double torque_unit_si(std::string_view unit) {
  const std::string u = lower(unit);
  if (u == "n-m" || u == "nm" || u == "n.m") return 1.0;
  if (u == "n-mm" || u == "nmm" || u == "n.mm") return 0.001;
  if (u == "lbf-in" || u == "lb-in") return 0.1129848290276167;
  if (u == "lbf-ft" || u == "lb-ft") return 1.3558179483314004;
  if (u == "kgf-cm" || u == "kg-cm") return 0.0980665;
  throw FormatError("torque unit '" + std::string(unit) +
                    "' is not one robocut knows (N-m, N-mm, lbf-in, lbf-ft, kgf-cm)");
}

NetFtDeviceConfig parse_netftapi2(std::string_view xml) {
  NetFtDeviceConfig c;
  c.cpf = positive(xml, "cfgcpf");
  c.cpt = positive(xml, "cfgcpt");
  bool found = false;
  c.force_unit = element(xml, "scfgfu", found);
  if (!found) throw FormatError("netftapi2.xml has no <scfgfu> (force unit)");
  c.torque_unit = element(xml, "scfgtu", found);
  if (!found) throw FormatError("netftapi2.xml has no <scfgtu> (torque unit)");
  c.force_unit_si = force_unit_si(c.force_unit);
  c.torque_unit_si = torque_unit_si(c.torque_unit);
  c.product = element(xml, "prodname", found);
  const std::string rate = element(xml, "comrdtrate", found);
  if (found) c.rdt_rate_hz = std::strtod(rate.c_str(), nullptr);
  return c;
}

NetFtDeviceConfig read_netft_config(const std::string& host, int port, int timeout_ms) {
  const std::string where = "http://" + host + ":" + std::to_string(port) + "/netftapi2.xml";
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  if (const int g = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res); g != 0)
    throw IoError(where + ": cannot resolve '" + host + "': " + gai_strerror(g));
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) {
    freeaddrinfo(res);
    throw IoError(where + ": socket: " + errno_text(errno));
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  const auto left_ms = [&] {
    return static_cast<int>(std::max<long long>(
        0, std::chrono::duration_cast<std::chrono::milliseconds>(deadline -
                                                                 std::chrono::steady_clock::now())
               .count()));
  };
  const int rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
  freeaddrinfo(res);
  if (rc != 0 && errno != EINPROGRESS) throw IoError(where + ": " + errno_text(errno));
  pollfd p{fd, POLLOUT, 0};
  if (::poll(&p, 1, left_ms()) != 1)
    throw IoError(where + ": no connection within " + std::to_string(timeout_ms) + " ms");
  int err = 0;
  socklen_t len = sizeof err;
  ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
  if (err != 0) throw IoError(where + ": " + errno_text(err));
  const std::string req =
      "GET /netftapi2.xml HTTP/1.0\r\nHost: " + host + "\r\nConnection: close\r\n\r\n";
  if (::send(fd, req.data(), req.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(req.size()))
    throw IoError(where + ": sending the request failed: " + errno_text(errno));
  std::string body;
  for (;;) {
    pollfd q{fd, POLLIN, 0};
    const int r = ::poll(&q, 1, left_ms());
    if (r <= 0)
      throw IoError(where + ": no complete answer within " + std::to_string(timeout_ms) + " ms");
    char b[4096];
    const ssize_t n = ::recv(fd, b, sizeof b, 0);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      throw IoError(where + ": " + errno_text(errno));
    }
    if (n == 0) break;
    body.append(b, static_cast<std::size_t>(n));
    if (body.size() > 1 << 20) throw FormatError(where + ": answer larger than 1 MiB");
  }
  const auto eol = body.find("\r\n");
  const std::string status = body.substr(0, eol);
  if (status.rfind("HTTP/1.", 0) != 0 || status.find(" 200") == std::string::npos)
    throw IoError(where + ": the sensor answered '" + status.substr(0, 80) + "'");
  const auto hdr_end = body.find("\r\n\r\n");
  if (hdr_end == std::string::npos) throw FormatError(where + ": no end of the HTTP header");
  try {
    return parse_netftapi2(std::string_view(body).substr(hdr_end + 4));
  } catch (const FormatError& e) {
    throw FormatError(where + ": " + e.what());
  }
}

NetFtDeviceConfig read_netft_config(const std::string& host, int port, int timeout_ms, int attempts,
                                    const std::function<void(int, const std::string&)>& on_retry) {
  attempts = std::max(attempts, 1);
  for (int k = 1;; ++k) {
    try {
      return read_netft_config(host, port, timeout_ms);
    } catch (const IoError& e) {
      if (k >= attempts) {
        throw IoError(e.what() + std::string(" (attempt ") + std::to_string(k) + " of " +
                      std::to_string(attempts) + ")");
      }
      if (on_retry) on_retry(k, e.what());
    }
  }
}

}  // namespace robocut::ft
