// Request parsing and validation of the command API: every bad input gets a named error code and
// a message that says what is allowed.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "robocut/daemon/api.hpp"

using namespace robocut;
using daemon::Command;
using daemon::parse_request;
using ::testing::HasSubstr;

namespace {
const common::ControlConfig kBounds{};
std::string code_of(const std::string& line) {
  const auto r = parse_request(line, kBounds);
  return r.request ? "" : r.error.code;
}
}  // namespace

TEST(Api, ParsesACutWithItsFields) {
  const auto r = parse_request(
      R"({"cmd":"cut","slices":3,"policy":"fixed","fz_n":-25,"vs_cm_s":1.5,"wait":true,"id":7})",
      kBounds);
  ASSERT_TRUE(r.request);
  EXPECT_EQ(r.request->cmd, Command::kCut);
  EXPECT_EQ(r.request->slices, 3);
  EXPECT_DOUBLE_EQ(*r.request->fz_n, -25.0);
  EXPECT_DOUBLE_EQ(*r.request->vs_cm_s, 1.5);
  EXPECT_TRUE(r.request->wait);
  EXPECT_EQ(r.request->id_json, "7");
  EXPECT_TRUE(r.request->record);
}

TEST(Api, DefaultsAreThePapersAndNothingIsSetSilently) {
  const auto r = parse_request(R"({"cmd":"cut"})", kBounds);
  ASSERT_TRUE(r.request);
  EXPECT_EQ(r.request->slices, 1);
  EXPECT_FALSE(r.request->fz_n.has_value());  // the daemon picks the knife's fixed policy
  EXPECT_FALSE(r.request->vs_cm_s.has_value());
  EXPECT_FALSE(r.request->wait);
}

TEST(Api, MalformedInputGetsANamedError) {
  EXPECT_EQ(code_of("{not json"), "parse_error");
  EXPECT_EQ(code_of("[1,2]"), "parse_error");
  EXPECT_EQ(code_of(R"({"slices":3})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":5})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"dance"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"status","verbose":true})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"cut","slices":"3"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"cut","slices":2.5})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"cut","wait":1})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"cut","policy":"magic"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"cut","frozen":true})"), "bad_request");  // fixed has no model
  EXPECT_EQ(code_of(R"({"cmd":"cut","policy":"ppo","model":""})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"cut","policy":"ppo","frozen":"yes"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"save_model"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"save_model","path":"../../etc/shadow"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"load_food"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"load_food","food":"Sweet Potato"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"record_start","path":"../etc/passwd"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"select_knife","dataset":"lab.csv"})"), "bad_request");
  EXPECT_EQ(code_of(R"({"cmd":"sim_fault","fault":"meteor"})"), "bad_request");
}

TEST(Api, APpoCutTakesItsModelAndTheFrozenFlag) {
  const auto r = parse_request(
      R"({"cmd":"cut","policy":"ppo","model":"/var/lib/robocut/models/a.model","frozen":true})",
      kBounds);
  ASSERT_TRUE(r.request) << r.error.message;
  EXPECT_EQ(r.request->policy, "ppo");
  EXPECT_EQ(r.request->model, "/var/lib/robocut/models/a.model");
  EXPECT_TRUE(r.request->frozen);
  const auto s = parse_request(R"({"cmd":"save_model","path":"mine.model"})", kBounds);
  ASSERT_TRUE(s.request) << s.error.message;
  EXPECT_EQ(s.request->path, "mine.model");
  EXPECT_FALSE(daemon::is_read_only(Command::kSaveModel));  // it writes a file
}

TEST(Api, OutOfRangeValuesNameTheBounds) {
  const auto r = parse_request(R"({"cmd":"cut","fz_n":-45})", kBounds);
  ASSERT_FALSE(r.request);
  EXPECT_EQ(r.error.code, "out_of_range");
  EXPECT_THAT(r.error.message, HasSubstr("fz_n = -45: allowed [-30, 0] N"));
  EXPECT_EQ(code_of(R"({"cmd":"cut","fz_n":5})"), "out_of_range");
  EXPECT_EQ(code_of(R"({"cmd":"cut","vs_cm_s":2.5})"), "out_of_range");
  EXPECT_EQ(code_of(R"({"cmd":"cut","slices":0})"), "out_of_range");
  EXPECT_EQ(code_of(R"({"cmd":"cut","slices":101})"), "out_of_range");
  EXPECT_EQ(code_of(R"({"cmd":"trial_cut","samples":1001})"), "out_of_range");
  // A narrower configuration narrows the API.
  common::ControlConfig narrow;
  narrow.target_force_min_n = -20;
  EXPECT_FALSE(parse_request(R"({"cmd":"cut","fz_n":-25})", narrow).request);
}

TEST(Api, AnOversizedLineIsRefused) {
  const std::string line = R"({"cmd":"status","x":")" + std::string(70000, 'a') + "\"}";
  const auto r = parse_request(line, kBounds);
  ASSERT_FALSE(r.request);
  EXPECT_EQ(r.error.code, "line_too_long");
}

TEST(Api, TheIdIsEchoedInErrorsWhenItCouldBeRead) {
  const auto r = parse_request(R"({"cmd":"cut","fz_n":-99,"id":"abc"})", kBounds);
  ASSERT_FALSE(r.request);
  const auto j = nlohmann::json::parse(daemon::error_reply(r.error));
  EXPECT_EQ(j["ok"], false);
  EXPECT_EQ(j["id"], "abc");
  EXPECT_EQ(j["error"]["code"], "out_of_range");
}

TEST(Api, ReadOnlyAndMotionClassesAreDisjoint) {
  for (Command c : {Command::kStatus, Command::kVersion, Command::kSubscribe}) {
    EXPECT_TRUE(daemon::is_read_only(c));
    EXPECT_FALSE(daemon::is_motion(c));
  }
  for (Command c : {Command::kHome, Command::kCut, Command::kSelectKnife, Command::kStop,
                    Command::kReset, Command::kShutdown}) {
    EXPECT_FALSE(daemon::is_read_only(c)) << daemon::command_name(c);
  }
}
