// libFuzzer target: arbitrary bytes through the RTDE reassembler, every payload decoder and the
// state decoder. Build with -DROBOCUT_FUZZ=ON (clang); run with tools/fuzz.sh.
#include <cstddef>
#include <cstdint>

#include "robocut/ur/robot_state.hpp"
#include "robocut/ur/rtde_codec.hpp"

using namespace robocut::ur;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Recipe kRecipe = [] {
    const std::string types = default_output_types();
    return Recipe::from_reply(default_output_fields(), types, 1, false);
  }();
  static const StateDecoder kDecoder(kRecipe);
  rtde::Reassembler r;
  // Feed in two uneven chunks to exercise reassembly across reads.
  const std::size_t cut = size / 3;
  r.feed({data, cut});
  rtde::Package p;
  rtde::Reassembler::Error e;
  RobotState s;
  auto drain = [&] {
    while (r.next(p, e)) {
      bool a;
      std::uint32_t v[4];
      std::uint8_t id, lvl;
      std::string_view sv, sv2;
      double f;
      std::uint16_t ver;
      rtde::decode_accepted(p, a);
      rtde::decode_urcontrol_version(p, v);
      if (rtde::decode_setup_reply(p, id, sv)) (void)rtde::split_names(sv);
      rtde::decode_text_message(p, sv, sv2, lvl);
      rtde::decode_setup_outputs_request(p, f, sv);
      rtde::decode_request_protocol_version(p, ver);
      if (p.type == rtde::Type::kDataPackage && !p.payload.empty())
        kDecoder.rt_decode(p.payload.subspan(1), s);
    }
  };
  drain();
  if (e == rtde::Reassembler::Error::kNone &&
      r.feed({data + cut, size - cut}) == rtde::Reassembler::Error::kNone)
    drain();
  return 0;
}
