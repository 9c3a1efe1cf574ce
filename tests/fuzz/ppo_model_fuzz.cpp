// libFuzzer target: a PPO model file through the loader. Half the inputs get their checksum line
// recomputed so mutations reach the parser behind it. Bad input must be a robocut::Error, and the
// policy must stay untouched (the loader's contract: a refused file changes nothing). The policy
// is a small one (1 x 8 hidden units) so that a model file is a few kB and the fuzzer runs fast;
// the parser is the same for every shape. ROBOCUT_FUZZ_WRITE_SEED=FILE writes its model as the
// seed (tests/fuzz/corpus/ppo_model/).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz_util.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/learn/model_file.hpp"
#include "robocut/learn/ppo.hpp"

using namespace robocut;

namespace {

learn::Ppo& policy() {
  static const common::LearnConfig kCfg = [] {
    common::LearnConfig c;
    c.hidden_layers = 1;
    c.hidden_units = 8;
    return c;
  }();
  static learn::Ppo ppo(kCfg, 0.9);
  return ppo;
}

const std::string& reference() {
  static const std::string kRef = learn::serialize_model(policy(), learn::ModelInfo{});
  return kRef;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* seed = std::getenv("ROBOCUT_FUZZ_WRITE_SEED")) {
    common::write_file_atomic(seed, reference());
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  learn::Ppo& ppo = policy();
  const std::string& before = reference();
  std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1) text = fuzz::with_valid_checksum(text);
  try {
    (void)learn::deserialize_model(text, "fuzz.model", ppo);
    // Accepted: put the reference policy back for the next input.
    (void)learn::deserialize_model(before, "reference", ppo);
  } catch (const Error&) {
    if (learn::serialize_model(ppo, learn::ModelInfo{}) != before) std::abort();
  }
  return 0;
}
