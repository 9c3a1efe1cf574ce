// netftapi2.xml as the Net F/T's web server serves it: counts per unit and the units, converted
// to counts per N and per N m; a missing or malformed field named.
#include <gtest/gtest.h>

#include <string>

#include "robocut/common/error.hpp"
#include "robocut/ft/netft_http.hpp"

using namespace robocut;

namespace {

std::string xml(const std::string& cpf, const std::string& fu, const std::string& cpt,
                const std::string& tu) {
  return "<?xml version=\"1.0\"?>\r\n<netft>\r\n<prodname>Net F/T Mini45</prodname>\r\n"
         "<cfgcpf>" +
         cpf + "</cfgcpf>\r\n<cfgcpt>" + cpt + "</cfgcpt>\r\n<scfgfu>" + fu +
         "</scfgfu>\r\n<scfgtu>" + tu + "</scfgtu>\r\n<comrdtrate>1000</comrdtrate>\r\n</netft>";
}

}  // namespace

TEST(NetFtHttp, CountsPerNewtonAndNewtonMetreComeFromTheSensorsOwnUnits) {
  const auto d = ft::parse_netftapi2(xml("1000000", "N", "1000000", "N-m"));
  EXPECT_EQ(d.product, "Net F/T Mini45");
  EXPECT_DOUBLE_EQ(d.counts_per_n(), 1e6);
  EXPECT_DOUBLE_EQ(d.counts_per_nm(), 1e6);
  EXPECT_DOUBLE_EQ(d.rdt_rate_hz, 1000);
}

TEST(NetFtHttp, ATorqueInNewtonMillimetresIsAThousandTimesMoreCountsPerNewtonMetre) {
  const auto d = ft::parse_netftapi2(xml("1000000", "N", "1000", "N-mm"));
  EXPECT_DOUBLE_EQ(d.counts_per_nm(), 1e6);
  const auto imp = ft::parse_netftapi2(xml("4448222", "lbf", "112985", "lbf-in"));
  EXPECT_NEAR(imp.counts_per_n(), 1e6, 1);
  EXPECT_NEAR(imp.counts_per_nm(), 1e6, 10);
}

TEST(NetFtHttp, AMissingOrNonNumericFieldIsNamed) {
  std::string bad = xml("1000000", "N", "1000000", "N-m");
  bad.replace(bad.find("<cfgcpt>"), std::string("<cfgcpt>1000000</cfgcpt>").size(), "");
  try {
    (void)ft::parse_netftapi2(bad);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("cfgcpt"), std::string::npos) << e.what();
  }
  try {
    (void)ft::parse_netftapi2(xml("many", "N", "1000000", "N-m"));
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("cfgcpf"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)ft::parse_netftapi2(xml("1000000", "stone", "1000000", "N-m")), FormatError);
  EXPECT_THROW((void)ft::parse_netftapi2(xml("-5", "N", "1000000", "N-m")), FormatError);
}
