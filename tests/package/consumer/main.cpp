// Uses the installed robocut::ur and robocut::ft: an RTDE request and a Net F/T RDT record,
// encoded and decoded; prints what it checked. Exit 0 when everything round-trips.
#include <cstdint>
#include <cstdio>
#include <vector>

#include "robocut/ft/rdt.hpp"
#include "robocut/ur/rtde_codec.hpp"

int main() {
  std::vector<std::uint8_t> buf(64);
  const std::size_t n = robocut::ur::rtde::encode_start(buf);
  if (n < 3) return 1;
  robocut::ft::rdt::Record r;
  r.rdt_sequence = 7;
  r.ft_sequence = 42;
  r.counts[2] = -1234567;
  std::uint8_t wire[robocut::ft::rdt::kRecordSize];
  robocut::ft::rdt::encode_record(r, wire);
  robocut::ft::rdt::Record back;
  robocut::ft::rdt::decode_record(wire, back);
  if (back.rdt_sequence != 7 || back.ft_sequence != 42 || back.counts[2] != -1234567) return 2;
  std::printf("consumer ok: RTDE start request %zu bytes, RDT record round-trips (Fz %d counts)\n",
              n, back.counts[2]);
  return 0;
}
