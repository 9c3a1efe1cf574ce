// libFuzzer target: robocut.toml text through the configuration loader. Bad input must be a
// robocut::Error naming the problem (a FormatError or UsageError), never another exception or a
// crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const robocut::common::Config c = robocut::common::parse_config(text, "fuzz.toml");
    (void)robocut::common::to_toml(c);
  } catch (const robocut::Error&) {
  }
  return 0;
}
