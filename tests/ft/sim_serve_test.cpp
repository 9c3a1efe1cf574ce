// robocut-sim serve as a separate process, read through the real Net F/T client: the simulated
// sensor on the wire reads the knife mount's gravity (the knife is in free air).
#include <gtest/gtest.h>

#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>

#include "../support/wait.hpp"
#include "robocut/ft/netft_udp.hpp"

using namespace robocut;

TEST(SimServe, StreamsThePlantsSensorOverNetFt) {
  FILE* p = popen(ROBOCUT_BIN_DIR
                  "/robocut-sim serve --netft-port 0 --rtde-port 0 --dashboard-port 0 "
                  "--primary-port 0 --seconds 20",
                  "r");
  ASSERT_NE(p, nullptr);
  char line[512] = {};
  ASSERT_NE(std::fgets(line, sizeof line, p), nullptr);
  const auto j = nlohmann::json::parse(line);
  ft::NetFtOptions o;
  o.port = j.at("netft_port").get<int>();
  o.sample_count = 500;
  ft::NetFtUdpSource src(o);
  src.start();
  ASSERT_TRUE(test::wait_until([&] { return src.stats().received >= 500; }));
  const auto s = src.stats();
  EXPECT_EQ(s.received, 500U);
  EXPECT_EQ(s.lost, 0U);
  ft::FtSample smp;
  ASSERT_TRUE(src.rt_latest(smp));
  // Mount 0.35 kg + knives 0.16 kg: 5.0 N of gravity, plus a bias of up to 2 N per axis.
  const double f = smp.wrench().force_n.norm();
  EXPECT_GT(f, 1.0);
  EXPECT_LT(f, 9.0);
  src.stop();
  // The robot side answers on its own port in the same process.
  EXPECT_GT(j.at("rtde_port").get<int>(), 0);
  EXPECT_GT(j.at("dashboard_port").get<int>(), 0);
  std::system(
      "pkill -INT -f 'robocut-sim serve --netft-port 0 --rtde-port 0 --dashboard-port 0 "
      "--primary-port 0 --seconds 20' >/dev/null 2>&1");
  pclose(p);
}
