// libFuzzer target: a knife model file through the loader (the checksum line, the feature
// specification, the scaler and the libsvm model). Half the inputs get their checksum line
// recomputed so mutations reach the parser behind it. Bad input must be a robocut::Error, never
// a crash inside libsvm.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "robocut/common/error.hpp"
#include "robocut/knife/classifier.hpp"

using namespace robocut;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1) text = fuzz::with_valid_checksum(text);
  try {
    const knife::KnifeModel m = knife::KnifeModel::deserialize(text, "fuzz.model");
    (void)m.serialize();
  } catch (const Error&) {
  }
  return 0;
}
