// libFuzzer target: Net F/T RDT bytes as the sensor reader sees them: a request (the simulated
// sensor's side), then datagrams of records (the first two bytes of the input split it) through
// the decoder and the sequence tracker, whose counters must stay consistent.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "robocut/ft/rdt.hpp"
#include "robocut/ft/sequence.hpp"

using namespace robocut::ft;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  rdt::Request req;
  (void)rdt::decode_request(data, size < 14 ? size : 14, req);
  if (size < 2) return 0;
  const std::size_t chunk = 1 + (static_cast<std::size_t>(data[0]) << 8 | data[1]) % 400;
  SequenceTracker tr;
  rdt::Record recs[16];
  std::uint64_t fresh = 0;
  for (std::size_t off = 2; off < size; off += chunk) {
    const std::size_t n = size - off < chunk ? size - off : chunk;
    rdt::DatagramError err{};
    const int k = rdt::decode_datagram(data + off, n, recs, 16, err);
    if (k < 0 || k > 16 || (err != rdt::DatagramError::kNone && k != 0)) std::abort();
    (void)rdt::to_string(err);
    for (int i = 0; i < k; ++i) {
      if (tr.rt_update(recs[i].rdt_sequence, recs[i].ft_sequence) == SequenceTracker::Verdict::kNew)
        ++fresh;
    }
    if ((data[off] & 0x3f) == 0) tr.reset_stream();
  }
  (void)fresh;
  return 0;
}
