// libFuzzer target: one command-API line (what any client that can connect may send) through
// the request parser, the stop fast path, and the error reply it produces. The parser must never
// throw, and every reply must be valid JSON (an invalid UTF-8 byte echoed back once stopped the
// daemon: issue 16, item 1).
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "robocut/common/config.hpp"
#include "robocut/daemon/api.hpp"

using namespace robocut;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const common::ControlConfig kBounds{};
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  const daemon::ParseResult r = daemon::parse_request(line, kBounds);
  if (!r.request) {
    const std::string reply = daemon::error_reply(r.error);
    if (!nlohmann::json::accept(reply)) std::abort();  // a reply the client cannot read
  }
  (void)daemon::is_stop_request(line);
  (void)daemon::printable(line);
  return 0;
}
