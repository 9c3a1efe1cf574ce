// libFuzzer target: a session log (header and rows, possibly truncated) through the streaming
// reader, and each line through the row parser of every format version. Bad input must be a
// robocut::Error naming the line, never another exception or a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "robocut/common/error.hpp"
#include "robocut/log/session_log.hpp"

using namespace robocut;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    log::SessionLogReader r(fuzz::as_file(data, size));
    log::LogRecord rec;
    while (r.next(rec)) {
    }
    (void)r.truncated_tail();
  } catch (const Error&) {
  }
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::size_t pos = 0;
  for (int lines = 0; pos < text.size() && lines < 64; ++lines) {
    const auto nl = text.find('\n', pos);
    const std::string line = text.substr(pos, nl == std::string::npos ? nl : nl - pos);
    log::LogRecord rec;
    for (int v = 1; v <= log::kFormatVersion; ++v) {
      (void)log::parse_row(line, rec, v, false);
      (void)log::parse_row(line, rec, v, true);
    }
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  return 0;
}
