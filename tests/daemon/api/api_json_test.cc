// The API's JSON: encoders give the documented keys (nulls where docs/api.md has them),
// decoders refuse what is not exactly a documented body, naming the field.
#include "gonio/api/api_json.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace gonio::api {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using json = nlohmann::ordered_json;

std::vector<std::string> keys(const json& j) {
  std::vector<std::string> out;
  for (const auto& [k, v] : j.items())
    out.push_back(k);
  return out;
}

TEST(ApiJson, IdleStatusHasEveryKeyWithNulls) {
  engine::Status s;
  s.since_utc = "2026-12-13T15:01:02.345Z";
  const json j = status_to_json(s);
  EXPECT_THAT(keys(j), ElementsAre("state", "since", "homed", "calibration", "run", "queue",
                                   "waiting", "suspended", "fault"));
  EXPECT_EQ(j["state"], "idle");
  EXPECT_EQ(j["homed"], false);
  EXPECT_TRUE(j["calibration"].is_null());
  EXPECT_TRUE(j["run"].is_null());
  EXPECT_TRUE(j["queue"].is_array() && j["queue"].empty());
  EXPECT_TRUE(j["waiting"].is_null());
  EXPECT_TRUE(j["suspended"].is_null());
  EXPECT_TRUE(j["fault"].is_null());
  s.state = engine::EngineState::kFaulted;
  s.fault = "emergency stop";
  s.suspended = engine::Suspension{"lamp off", "t", true};
  const json f = status_to_json(s);
  EXPECT_EQ(f["state"], "faulted");
  EXPECT_EQ(f["fault"], "emergency stop");
  EXPECT_EQ(f["suspended"]["reason"], "lamp off");
  EXPECT_EQ(f["suspended"]["auto_resume"], true);
}

TEST(ApiJson, RunsAndTargetsAsDocumented) {
  store::RunInfo r;
  r.id = 3;
  r.uuid = "u";
  r.state = store::RunState::kFinished;
  r.provenance.sample_id = "glossy-1";
  r.provenance.operator_name = "op";
  r.calibration_id = "c1";
  r.targets = 120;
  r.done = 118;
  r.failed = 2;
  r.plan = "[targets]";
  EXPECT_THAT(keys(run_to_json(r)),
              ElementsAre("id", "uuid", "state", "sample", "operator", "targets", "done", "failed",
                          "calibration", "created", "started", "finished"));
  EXPECT_EQ(run_to_json(r)["state"], "finished");
  EXPECT_EQ(run_to_json(r)["calibration"], "c1");
  store::TargetInfo t;
  t.index = 4;
  t.state = store::TargetState::kFailed;
  t.attempts = 3;
  t.error = "axis tilt: stalled";
  t.spec.theta_i_deg = 30;
  const json detail = run_detail_to_json(r, std::vector<store::TargetInfo>{t});
  EXPECT_EQ(detail["plan"], "[targets]");
  EXPECT_EQ(detail["provenance"]["sample_id"], "glossy-1");
  EXPECT_THAT(keys(detail["target_list"][0]),
              ElementsAre("index", "state", "attempts", "error", "theta_i", "phi_i", "theta_o",
                          "phi_o", "started", "committed"));
  EXPECT_EQ(detail["target_list"][0]["state"], "failed");
  EXPECT_EQ(detail["target_list"][0]["error"], "axis tilt: stalled");
}

TEST(ApiJson, DumpNeverThrowsOnInvalidUtf8AndDescriptionsAreShort) {
  const json bad = {{"name", std::string("dev\xff\xfe")}};
  EXPECT_NO_THROW(dump(bad));
  EXPECT_THAT(dump(bad), HasSubstr("dev\xef\xbf\xbd"));
  const std::string text = describe_value(json(std::string(500, 'x')), 20);
  EXPECT_EQ(text, "\"" + std::string(19, 'x') + "…");
  EXPECT_EQ(describe_value(json(1.5)), "1.5");
}

TEST(ApiJson, BodiesMustBeJsonObjects) {
  EXPECT_TRUE(parse_body("")->empty());
  EXPECT_TRUE(parse_body(" \r\n")->empty());
  EXPECT_EQ(parse_body("null").error().message, "body = null: must be a JSON object");
  EXPECT_EQ(parse_body("\"x\"").error().message, "body = \"x\": must be a JSON object");
  EXPECT_THAT(parse_body("{\"a\": }").error().message,
              HasSubstr("body: malformed JSON: parse error at line 1, column 7"));
  EXPECT_THAT(parse_body("{\"a\": \"\xff\"}").error().message, HasSubstr("body: malformed JSON"));
  EXPECT_THAT(parse_body("{} {}").error().message, HasSubstr("body: malformed JSON"));
  // Nesting is bounded before parsing; brackets inside strings do not count.
  std::string deep = std::string(33, '[') + std::string(33, ']');
  EXPECT_EQ(parse_body(deep).error().message, "body: nested deeper than 32 levels");
  std::string ok = "{\"a\": " + std::string(30, '[') + std::string(30, ']') + ", \"s\": \"" +
                   std::string(100, '[') + "\"}";
  EXPECT_TRUE(parse_body(ok));
  // A number beyond a double is refused, by the parser or as not finite.
  EXPECT_FALSE(parse_capture_request(R"({"exposure_us": 1e999})"));
}

TEST(ApiJson, SubmitRequests) {
  auto r = parse_submit_request(
      R"({"plan": "[x]", "plan_name": "a.toml", "files": {"lists/p.csv": "t"}})");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->plan_text, "[x]");
  EXPECT_EQ(r->plan_name, "a.toml");
  EXPECT_EQ(r->files.at("lists/p.csv"), "t");
  EXPECT_FALSE(r->allow_uncalibrated);
  EXPECT_EQ(parse_submit_request(R"({"plan": "[x]"})")->plan_name, "plan.toml");
  EXPECT_EQ(parse_submit_request(R"({"plan": "  \n"})").error().message,
            "body.plan: empty: it must be the plan file's text");
  EXPECT_EQ(parse_submit_request(R"({"plan": 5})").error().message,
            "body.plan = 5: must be a string");
  EXPECT_EQ(parse_submit_request(R"({"plan": "x", "plan_name": "a/b.toml"})").error().message,
            R"(body.plan_name = "a/b.toml": must be a plain file name (no folders))");
  for (const char* name : {"/etc/passwd", "../x", "a/../b", "a//b", "./a", ""}) {
    SCOPED_TRACE(name);
    const std::string body = std::string(R"({"plan": "x", "files": {")") + name + R"(": "t"}})";
    EXPECT_THAT(parse_submit_request(body).error().message,
                HasSubstr("must be a relative path inside the plan's folder"));
  }
  EXPECT_EQ(parse_submit_request(R"({"plan": "x", "files": {"a.csv": 3}})").error().message,
            R"(body.files["a.csv"] = 3: must be a string (the file's text))");
  EXPECT_EQ(parse_submit_request(R"({"plan": "x", "files": []})").error().message,
            "body.files = []: must be an object");
  EXPECT_EQ(
      parse_submit_request(R"({"plan": "x", "plan name": 1})").error().message,
      R"(body."plan name": unknown key (known keys: plan, plan_name, files, allow_uncalibrated))");
}

TEST(ApiJson, ControlRequests) {
  EXPECT_EQ(*parse_pause_request(""), engine::PauseMode::kAtBoundary);
  EXPECT_EQ(*parse_pause_request(R"({"mode": "now"})"), engine::PauseMode::kNow);
  EXPECT_EQ(*parse_continue_request(R"({"request": "op-7"})"), "op-7");
  EXPECT_EQ(parse_continue_request(R"({"request": ""})").error().message,
            "body.request = \"\": must name the waiting request");
  EXPECT_TRUE(parse_empty_request("{}"));
  EXPECT_TRUE(parse_empty_request(""));
  EXPECT_FALSE(parse_empty_request("[]"));

  auto move = parse_move_request(R"({"theta_i": 30, "phi_i": -10.5, "theta_o": 40, "phi_o": 180})");
  ASSERT_TRUE(move);
  ASSERT_TRUE(move->pair);
  EXPECT_DOUBLE_EQ(move->pair->in.phi_deg, -10.5);
  EXPECT_DOUBLE_EQ(move->pair->out.theta_deg, 40);
  EXPECT_FALSE(move->joints);
  auto joints =
      parse_move_request(R"({"joints": {"light": 1, "detector": 2, "tilt": 3, "azimuth": 4}})");
  ASSERT_TRUE(joints && joints->joints);
  EXPECT_DOUBLE_EQ(joints->joints->azimuth_deg, 4);
  EXPECT_EQ(parse_move_request("{}").error().message,
            "body: give theta_i, phi_i, theta_o, phi_o (degrees) or \"joints\"");
  EXPECT_EQ(
      parse_move_request(R"({"joints": {"light": 1, "detector": 2, "tilt": 3}})").error().message,
      "body.joints.azimuth: required number is missing");
  EXPECT_EQ(parse_move_request(
                R"({"joints": {"light": 1, "detector": 2, "tilt": 3, "azimuth": 4, "x": 0}})")
                .error()
                .message,
            "body.joints.x: unknown key (known keys: light, detector, tilt, azimuth)");
  EXPECT_EQ(parse_move_request(R"({"theta_i": 30, "phi_i": 400, "theta_o": 40, "phi_o": 180})")
                .error()
                .message,
            "body.phi_i = 400: must be in [-360, 360]");

  auto capture = parse_capture_request("");
  ASSERT_TRUE(capture);
  EXPECT_DOUBLE_EQ(capture->exposure_us, 10000);
  EXPECT_FALSE(capture->dark);
  EXPECT_EQ(parse_capture_request(R"({"exposure_us": 0})").error().message,
            "body.exposure_us = 0: must be in (0, 3.6e9] (microseconds)");
  EXPECT_EQ(parse_calibrate_request(R"({"instrument_name": "ref4-lab2"})")->instrument_name,
            "ref4-lab2");
  EXPECT_THAT(parse_calibrate_request(R"({"instrument_name": "../x"})").error().message,
              HasSubstr("body.instrument_name = \"../x\""));
  auto fit = parse_fit_request("");
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->model, "auto");
  EXPECT_EQ(fit->loss, "log");
  EXPECT_EQ(parse_fit_request(R"({"loss": "l2"})").error().message,
            R"(body.loss = "l2": must be "log", "relative" or "cosine")");
}

TEST(ApiJson, CalibrateRequestsNameTheWhiteStandardsCertificate) {
  auto none = parse_calibrate_request("");
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->white_standard);
  auto r = parse_calibrate_request(
      R"({"white_standard": {"reflectance_factor": 0.952, "reflectance_factor_sigma": 0.0024,
          "serial": "SRS-95-0417", "certificate_date": "2026-03-01"}})");
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->white_standard);
  EXPECT_EQ(r->white_standard->reflectance_factor, 0.952);
  EXPECT_EQ(r->white_standard->reflectance_factor_sigma, 0.0024);
  EXPECT_EQ(r->white_standard->serial, "SRS-95-0417");
  EXPECT_EQ(r->white_standard->certificate_date, "2026-03-01");
  EXPECT_FALSE(r->white_standard->table);
  // A certified table sent as the text of a sample file.
  auto t = parse_calibrate_request(
      R"({"white_standard": {"table": "theta_i,phi_i,theta_o,phi_o,brdf\n0,0,30,0,0.30\n0,0,60,0,0.29\n",
          "table_name": "srs95.csv", "table_relative_sigma": 0.004}})");
  ASSERT_TRUE(t) << t.error().message;
  ASSERT_TRUE(t->white_standard && t->white_standard->table);
  EXPECT_EQ(t->white_standard->table->size(), 2u);
  EXPECT_EQ(t->white_standard->table_name(), "srs95.csv");
  EXPECT_EQ(t->white_standard->relative_sigma(), 0.004);

  const auto error = [](std::string_view body) {
    auto e = parse_calibrate_request(body);
    return e ? std::string("(accepted)") : e.error().message;
  };
  EXPECT_EQ(error(R"({"white_standard": 0.95})"), "body.white_standard = 0.95: must be an object");
  EXPECT_EQ(error(R"({"white_standard": {"reflectance_factor": 2}})"),
            "body.white_standard.reflectance_factor = 2: must be in [0.001, 1.2]");
  EXPECT_EQ(
      error(R"({"white_standard": {"reflectance_factor": 0.5, "reflectance_factor_sigma": 0.3}})"),
      "body.white_standard.reflectance_factor_sigma = 0.3: must be in [0, 0.25]");
  EXPECT_THAT(error(R"({"white_standard": {"serial": "SRS-1"}})"),
              HasSubstr("a certificate states reflectance_factor or a certified table"));
  EXPECT_THAT(error(R"({"white_standard": {"table": "x", "reflectance_factor_sigma": 0.01}})"),
              HasSubstr("reflectance_factor_sigma: given with a certified table"));
  EXPECT_THAT(error(R"({"white_standard": {"table": "x", "table_name": "../cert.csv"}})"),
              HasSubstr("body.white_standard.table_name = \"../cert.csv\": must be a plain file"));
  EXPECT_THAT(
      error(
          R"({"white_standard": {"reflectance_factor": 0.95, "certificate_date": "1 March 2026"}})"),
      HasSubstr("body.white_standard: white standard's certificate: certificate_date"));
  EXPECT_EQ(
      error(R"({"white_standard": {"reflectance_factor": 0.95, "table_relative_sigma": 0.01}})"),
      "body.white_standard.table_relative_sigma: given without a table");
  EXPECT_THAT(error(R"({"white_standard": {"table": "theta_i,phi_i\n0,0\n"}})"),
              HasSubstr("body.white_standard.table (certified-table.csv)"));
  EXPECT_THAT(error(R"({"white_standard": {"table": "x", "reflectance_factor": 0.9}})"),
              HasSubstr("not both"));
  EXPECT_THAT(error(R"({"white_standard": {"R": 0.9}})"),
              HasSubstr("body.white_standard.R: unknown key"));
}

}  // namespace
}  // namespace gonio::api
