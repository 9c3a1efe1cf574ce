// libFuzzer target: recorded F/T and pose files as users bring them (ROS `rostopic echo -p`
// WrenchStamped and PoseStamped CSV, plain t,x,y,z, robocut session logs) through the loaders of
// the file sensor and robocut-replay --ft/--pose. Bad input must be a robocut::Error naming the
// file and line, never another exception or a crash.
#include <cstddef>
#include <cstdint>

#include "fuzz_util.hpp"
#include "robocut/common/error.hpp"
#include "robocut/ft/file_source.hpp"
#include "robocut/replay/ft_replay.hpp"

using namespace robocut;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = fuzz::as_file(data, size);
  try {
    const ft::RecordedWrenches w = ft::RecordedWrenches::load(path);
    (void)w.samples.size();
  } catch (const Error&) {
  }
  try {
    const replay::PoseTrack p = replay::PoseTrack::load(path);
    (void)p;
  } catch (const Error&) {
  }
  return 0;
}
