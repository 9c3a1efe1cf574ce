// The calibration read against a scripted web server on loopback: one behaviour per connection
// (silent, closed at once, an answer that does not parse, the real page). Facts asserted: which
// attempt succeeded, how many connections were made, what each failure said. Kernel-assigned
// port; the only timeout is the client's, waited out on a server that never answers.
#include <arpa/inet.h>
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "robocut/common/error.hpp"
#include "robocut/ft/netft_http.hpp"

using namespace robocut;

namespace {

enum class Answer { kSilent, kClose, kGarbage, kPage };

const char* const kPage =
    "<?xml version=\"1.0\"?>\r\n<netft>\r\n<prodname>Net F/T Mini45</prodname>\r\n"
    "<cfgcpf>1000000</cfgcpf>\r\n<cfgcpt>1000</cfgcpt>\r\n<scfgfu>N</scfgfu>\r\n"
    "<scfgtu>N-mm</scfgtu>\r\n<comrdtrate>1000</comrdtrate>\r\n</netft>";

/// Accepts one connection per scripted answer, in order, then stops listening.
class ScriptedWebServer {
 public:
  explicit ScriptedWebServer(std::vector<Answer> script) : script_(std::move(script)) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        ::listen(fd_, 4) != 0)
      throw std::runtime_error("cannot listen on loopback");
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    th_ = std::thread([this] { serve(); });
  }
  ~ScriptedWebServer() {
    ::shutdown(fd_, SHUT_RDWR);
    if (th_.joinable()) th_.join();
    ::close(fd_);
  }
  ScriptedWebServer(const ScriptedWebServer&) = delete;
  ScriptedWebServer& operator=(const ScriptedWebServer&) = delete;
  [[nodiscard]] int port() const { return port_; }
  /// Connections accepted so far (complete once the client has returned or thrown).
  [[nodiscard]] int connections() const { return connections_.load(); }

 private:
  void serve() {
    for (const Answer a : script_) {
      const int c = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (c < 0) return;
      ++connections_;
      char req[2048];
      (void)::recv(c, req, sizeof req, 0);  // the GET (one segment on loopback)
      std::string out;
      if (a == Answer::kSilent) {
        while (::recv(c, req, sizeof req, 0) > 0) {
        }  // until the client gives up and closes
      } else if (a == Answer::kGarbage) {
        out = "HTTP/1.0 200 OK\r\nContent-Type: text/xml\r\n\r\n<netft><cfgcpf>many</cfgcpf>";
      } else if (a == Answer::kPage) {
        out = std::string("HTTP/1.0 200 OK\r\nContent-Type: text/xml\r\n\r\n") + kPage;
      }
      if (!out.empty()) (void)::send(c, out.data(), out.size(), MSG_NOSIGNAL);
      ::close(c);
    }
  }
  std::vector<Answer> script_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<int> connections_{0};
  std::thread th_;
};

struct Retry {
  int attempt;
  std::string why;
};

}  // namespace

TEST(NetFtHttpRetry, ASensorThatMissesItsFirstAnswerIsReadOnTheSecondAttempt) {
  ScriptedWebServer web({Answer::kSilent, Answer::kPage});
  std::vector<Retry> retries;
  const auto d =
      ft::read_netft_config("127.0.0.1", web.port(), 2000, 3, [&](int k, const std::string& why) {
        retries.push_back({k, why});
      });
  EXPECT_DOUBLE_EQ(d.counts_per_n(), 1e6);
  EXPECT_DOUBLE_EQ(d.counts_per_nm(), 1e6);
  EXPECT_EQ(web.connections(), 2);
  ASSERT_EQ(retries.size(), 1u);
  EXPECT_EQ(retries[0].attempt, 1);
  EXPECT_NE(retries[0].why.find("no complete answer within 2000 ms"), std::string::npos)
      << retries[0].why;
}

TEST(NetFtHttpRetry, AConnectionClosedWithoutAnAnswerIsTriedAgainUntilTheAttemptsRunOut) {
  ScriptedWebServer web({Answer::kClose, Answer::kClose, Answer::kClose, Answer::kPage});
  int told = 0;
  try {
    (void)ft::read_netft_config("127.0.0.1", web.port(), 2000, 3,
                                [&](int, const std::string&) { ++told; });
    FAIL() << "read a calibration from a server that never answered";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("attempt 3 of 3"), std::string::npos) << m;
    EXPECT_NE(m.find("netftapi2.xml"), std::string::npos) << "names the page: " << m;
  }
  EXPECT_EQ(told, 2) << "the last failure is thrown, not reported as a retry";
  EXPECT_EQ(web.connections(), 3) << "no fourth attempt";
}

TEST(NetFtHttpRetry, AnAnswerThatDoesNotParseIsThrownAtOnceNotRetried) {
  ScriptedWebServer web({Answer::kGarbage, Answer::kPage});
  int told = 0;
  try {
    (void)ft::read_netft_config("127.0.0.1", web.port(), 2000, 3,
                                [&](int, const std::string&) { ++told; });
    FAIL() << "a malformed page was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("cfgcpf"), std::string::npos) << e.what();
  }
  EXPECT_EQ(told, 0);
  EXPECT_EQ(web.connections(), 1);
}
