// F/T figures: RDT decode cost per record, and latency from a datagram leaving the sender to the
// compensated sample being visible in the source's slot, at 1 kHz over 10 s.
#include <arpa/inet.h>
#include <benchmark/benchmark.h>

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>
#include "latency_counters.hpp"

#include <algorithm>
#include <thread>
#include <vector>

#include "robocut/common/clock.hpp"
#include "robocut/ft/netft_udp.hpp"
#include "robocut/ft/rdt.hpp"
#include "robocut/rt/periodic_timer.hpp"

using namespace robocut;
namespace rdt = ft::rdt;

static void BM_RdtDecodeDatagram(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  std::vector<std::uint8_t> buf(36 * static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    rdt::Record r;
    r.rdt_sequence = static_cast<std::uint32_t>(i + 1);
    r.counts[2] = -5000000 + i;
    rdt::encode_record(r, buf.data() + 36 * i);
  }
  rdt::Record out[64];
  rdt::DatagramError e;
  for (auto _ : st) {
    benchmark::DoNotOptimize(rdt::decode_datagram(buf.data(), buf.size(), out, 64, e));
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * n);  // records per second
}
BENCHMARK(BM_RdtDecodeDatagram)->Arg(1)->Arg(10)->Arg(40);

// One iteration = 10 s of 1 kHz datagrams; reports p50/p99/max of send -> visible in the slot.
static void BM_DatagramToSlotLatency1kHz(benchmark::State& st) {
  for (auto _ : st) {
    int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t l = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &l);
    ft::NetFtOptions o;
    o.port = ntohs(a.sin_port);
    o.realtime_thread = true;
    ft::NetFtUdpSource src(o);
    sockaddr_in peer{};
    std::thread starter([&] { src.start(); });
    std::uint8_t req[64];
    socklen_t pl = sizeof peer;
    ::recvfrom(fd, req, sizeof req, 0, reinterpret_cast<sockaddr*>(&peer), &pl);
    common::MonotonicClock clock;
    auto send = [&](std::uint32_t seq) {
      rdt::Record r;
      r.rdt_sequence = seq;
      r.ft_sequence = seq;
      std::uint8_t b[36];
      rdt::encode_record(r, b);
      ::sendto(fd, b, 36, 0, reinterpret_cast<sockaddr*>(&peer), sizeof peer);
    };
    send(1);
    starter.join();
    rt::PeriodicTimer timer(clock, 1'000'000);
    timer.start();
    std::vector<std::int64_t> lat;
    lat.reserve(10000);
    ft::FtSample s;
    for (std::uint32_t seq = 2; seq <= 10001; ++seq) {
      timer.rt_wait_next();
      const auto t0 = clock.now_ns();
      send(seq);
      while (!(src.rt_latest(s) && s.sequence == seq)) {
        if (clock.now_ns() - t0 > 50'000'000) break;  // lost: skip
      }
      if (s.sequence == seq) lat.push_back(clock.now_ns() - t0);
    }
    src.stop();
    ::close(fd);
    bench::report_latency(st, lat, "samples");
  }
}
BENCHMARK(BM_DatagramToSlotLatency1kHz)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

BENCHMARK_MAIN();
