// Hardware test (ROBOCUT_HARDWARE_TESTS=ON): the SocketCAN transport on vcan0, a frame sent on
// one socket arrives on another with its id, length and payload.
#include <gtest/gtest.h>

#include "robocut/ft/can.hpp"

using namespace robocut::ft;

TEST(Vcan, FramesRoundTripThroughTheKernel) {
  SocketCanTransport a("vcan0"), b("vcan0");
  b.set_filters({can_oem::make_id(0x20, can_oem::kReadSg)});
  CanFrame f = can_oem::read_sg_request(0x20);
  f.dlc = 2;
  f.data[0] = 0xAB;
  f.data[1] = 0xCD;
  a.send(f);
  CanFrame g;
  ASSERT_TRUE(b.receive(g, 1000));
  EXPECT_EQ(g.id, f.id);
  EXPECT_EQ(g.dlc, 2);
  EXPECT_EQ(g.data[1], 0xCD);
}
