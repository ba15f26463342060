// The API server over real loopback TCP with an httplib client, against a FakeControl:
// authentication, the error statuses of docs/api.md with messages naming the field, the
// routes' JSON, and that the server carries on after every bad request.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "server_fixture.h"

namespace gonio::api::testing {
namespace {

using nlohmann::json;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr const char* kJson = "application/json";

class Server : public ServerTest {
 protected:
  // The server still answers a plain request: nothing a bad request did stopped it.
  void expect_still_serving() {
    auto r = http().Get("/api/v1/status");
    ASSERT_TRUE(r) << httplib::to_string(r.error());
    EXPECT_EQ(r->status, 200);
  }
};

TEST_F(Server, StatusIsTheEngineStatusAsDocumented) {
  engine::Status s;
  s.state = engine::EngineState::kRunning;
  s.since_utc = "2026-12-13T15:01:02.345Z";
  s.homed = true;
  s.calibration_id = "9f86d081";
  engine::RunProgress run;
  run.run = 3;
  run.uuid = "u-3";
  run.sample_id = "glossy-1";
  run.targets = 120;
  run.done = 37;
  engine::CurrentTarget current;
  current.index = 37;
  current.stage = engine::TargetStage::kExpose;
  current.pair = {{30, 0}, {40, 180}};
  current.joints = {30, -40, 0, 0};
  run.current = current;
  run.elapsed_s = 512.3;
  run.eta_s = 1210;
  s.run = run;
  s.queue.push_back({4, "u-4", "white-tile", 50, "2026-12-13T15:00:00.000Z"});
  s.waiting = engine::OperatorRequest{"op-7", "mount:white_standard", "mount it", "t"};
  control_.set_status(s);

  auto r = http().Get("/api/v1/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), kJson);
  const json j = body(r);
  EXPECT_EQ(j["state"], "running");
  EXPECT_EQ(j["homed"], true);
  EXPECT_EQ(j["calibration"], "9f86d081");
  EXPECT_EQ(j["run"]["id"], 3);
  EXPECT_EQ(j["run"]["done"], 37);
  EXPECT_EQ(j["run"]["targets"], 120);
  EXPECT_EQ(j["run"]["current"]["stage"], "expose");
  EXPECT_DOUBLE_EQ(j["run"]["current"]["theta_o"].get<double>(), 40);
  EXPECT_DOUBLE_EQ(j["run"]["current"]["joints"]["detector"].get<double>(), -40);
  EXPECT_DOUBLE_EQ(j["run"]["eta_s"].get<double>(), 1210);
  EXPECT_EQ(j["queue"][0]["run"], 4);
  EXPECT_EQ(j["queue"][0]["sample"], "white-tile");
  EXPECT_EQ(j["waiting"]["id"], "op-7");
  EXPECT_TRUE(j["suspended"].is_null());
  EXPECT_TRUE(j["fault"].is_null());
}

TEST_F(Server, PostsNeedTheBearerToken) {
  control_.set_state(engine::EngineState::kRunning);
  httplib::Client anonymous("127.0.0.1", server_->port());
  auto none = anonymous.Post("/api/v1/pause", R"({"mode": "now"})", kJson);
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(error_code(none), "unauthorized");
  EXPECT_THAT(error_message(none), HasSubstr("missing Authorization"));
  EXPECT_EQ(none->get_header_value("WWW-Authenticate"), "Bearer realm=\"goniod\"");

  std::string wrong = token_;
  wrong[10] = wrong[10] == 'a' ? 'b' : 'a';
  auto bad = http().Post("/api/v1/pause", {{"Authorization", "Bearer " + wrong}},
                         R"({"mode": "now"})", kJson);
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 401);
  EXPECT_THAT(error_message(bad), HasSubstr("wrong token"));
  auto shorter = http().Post("/api/v1/pause", {{"Authorization", "Bearer " + token_.substr(1)}},
                             R"({"mode": "now"})", kJson);
  ASSERT_TRUE(shorter);
  EXPECT_EQ(shorter->status, 401);
  auto basic = http().Post("/api/v1/pause", {{"Authorization", "Basic " + token_}},
                           R"({"mode": "now"})", kJson);
  ASSERT_TRUE(basic);
  EXPECT_EQ(basic->status, 401);
  EXPECT_THAT(error_message(basic), HasSubstr("not a Bearer token"));
  // Refused requests never reached the engine.
  EXPECT_TRUE(control_.calls().empty());
  EXPECT_EQ(body(http().Get("/api/v1/status"))["state"], "running");

  // The scheme is case-insensitive (RFC 7235 §2.1).
  auto good = http().Post("/api/v1/pause", {{"Authorization", "bearer " + token_}},
                          R"({"mode": "now"})", kJson);
  ASSERT_TRUE(good);
  EXPECT_EQ(good->status, 200);
  EXPECT_EQ(body(good)["state"], "paused");
  EXPECT_THAT(control_.calls(), ElementsAre("pause now"));
}

TEST_F(Server, BadBodiesGet400NamingTheFieldAndChangeNothing) {
  struct Case {
    std::string path;
    std::string body;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"/api/v1/pause", R"({"mode": )", "body: malformed JSON: parse error at line 1"},
      {"/api/v1/pause", R"([1, 2])", "body = [1,2]: must be a JSON object"},
      {"/api/v1/pause", R"({"mode": "later"})",
       R"(body.mode = "later": must be "boundary" or "now")"},
      {"/api/v1/pause", R"({"mode": "now", "colour": 1})",
       "body.colour: unknown key (known keys: mode)"},
      {"/api/v1/move", R"({"theta_i": "x", "phi_i": 0, "theta_o": 40, "phi_o": 180})",
       R"(body.theta_i = "x": must be a number)"},
      {"/api/v1/move", R"({"theta_i": 30, "phi_i": 0, "phi_o": 180})",
       "body.theta_o: required number is missing"},
      {"/api/v1/move", R"({"theta_i": 95, "phi_i": 0, "theta_o": 40, "phi_o": 180})",
       "body.theta_i = 95: must be in [0, 90]"},
      {"/api/v1/move", R"({"joints": {"light": 1, "detector": -20, "tilt": true, "azimuth": 0}})",
       "body.joints.tilt = true: must be a number"},
      {"/api/v1/continue", "{}", "body.request: required string is missing"},
      {"/api/v1/continue", R"({"request": 7})", "body.request = 7: must be a string"},
      {"/api/v1/capture", R"({"exposure_us": -5})", "body.exposure_us = -5: must be in (0, 3.6e9]"},
      {"/api/v1/capture", R"({"dark": "yes"})", R"(body.dark = "yes": must be true or false)"},
      {"/api/v1/runs", R"({"plan_name": "x.toml"})", "body.plan: required string is missing"},
      {"/api/v1/runs", R"({"plan": "a = 1", "files": {"../etc/passwd": "x"}})",
       R"(body.files["../etc/passwd"]: must be a relative path)"},
      {"/api/v1/runs", R"({"plan": "a = 1", "allow_uncalibrated": 1})",
       "body.allow_uncalibrated = 1: must be true or false"},
      {"/api/v1/resume", R"({"now": true})", "body.now: unknown key (known keys: none)"},
      {"/api/v1/calibrate", R"({"white_standard": {"reflectance_factor": 2}})",
       "body.white_standard.reflectance_factor = 2: must be in [0.001, 1.2]"},
      {"/api/v1/calibrate", R"({"white_standard": {"table": "theta_i\n1\n"}})",
       "body.white_standard.table (certified-table.csv)"},
      {"/api/v1/pause", std::string(40, '['), "body: nested deeper than 32 levels"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.path + " " + c.body);
    auto r = http().Post(c.path, auth(), c.body, kJson);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400);
    EXPECT_EQ(error_code(r), "invalid_argument");
    EXPECT_THAT(error_message(r), HasSubstr(c.message));
    expect_still_serving();
  }
  EXPECT_TRUE(control_.calls().empty());
}

TEST_F(Server, UnknownRoutesAndMethods) {
  auto missing = http().Get("/api/v1/nothing");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(error_code(missing), "not_found");
  EXPECT_THAT(error_message(missing), HasSubstr("GET /api/v1/nothing"));
  EXPECT_EQ(http().Get("/api/v1/status/")->status, 404);
  EXPECT_EQ(http().Get("/")->status, 404);

  auto get_pause = http().Get("/api/v1/pause");
  ASSERT_TRUE(get_pause);
  EXPECT_EQ(get_pause->status, 405);
  EXPECT_EQ(error_code(get_pause), "method_not_allowed");
  EXPECT_EQ(get_pause->get_header_value("Allow"), "POST");
  auto post_status = http().Post("/api/v1/status", auth(), "{}", kJson);
  ASSERT_TRUE(post_status);
  EXPECT_EQ(post_status->status, 405);
  EXPECT_EQ(post_status->get_header_value("Allow"), "GET, HEAD");
  auto put = http().Put("/api/v1/runs", auth(), "{}", kJson);
  ASSERT_TRUE(put);
  EXPECT_EQ(put->status, 405);
  EXPECT_EQ(put->get_header_value("Allow"), "GET, POST, HEAD");
  auto del = http().Delete("/api/v1/runs/3", auth());
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 405);

  // A path near httplib's limit of 8192 bytes is just not found; over it, 414.
  auto long_path = http().Get("/api/v1/" + std::string(8000, 'a'));
  ASSERT_TRUE(long_path);
  EXPECT_EQ(long_path->status, 404);
  auto too_long = http().Get("/api/v1/" + std::string(9000, 'a'));
  ASSERT_TRUE(too_long);
  EXPECT_EQ(too_long->status, 414);
  EXPECT_THAT(error_message(too_long), HasSubstr("too long"));

  auto query = http().Get("/api/v1/status?verbose=1");
  ASSERT_TRUE(query);
  EXPECT_EQ(query->status, 400);
  EXPECT_EQ(error_message(query), "query.verbose: unknown parameter (known: none)");
  auto head = http().Head("/api/v1/status");
  ASSERT_TRUE(head);
  EXPECT_EQ(head->status, 200);
  EXPECT_TRUE(head->body.empty());
  expect_still_serving();
  EXPECT_TRUE(control_.calls().empty());
}

TEST_F(Server, EngineRefusalsKeepTheirMessageAndGetTheirStatus) {
  // 409: the state does not allow it (the fake is idle).
  auto pause = http().Post("/api/v1/pause", auth(), R"({"mode": "boundary"})", kJson);
  ASSERT_TRUE(pause);
  EXPECT_EQ(pause->status, 409);
  EXPECT_EQ(error_code(pause), "not_ready");
  EXPECT_EQ(error_message(pause), "pause: the engine is idle, not running");

  control_.fail("home", ErrorCode::kTimeout, "axis light: no reply from unit 1 after 200 ms");
  auto home = http().Post("/api/v1/home", auth(), "", kJson);
  ASSERT_TRUE(home);
  EXPECT_EQ(home->status, 503);
  EXPECT_EQ(error_code(home), "unavailable");
  EXPECT_EQ(error_message(home), "axis light: no reply from unit 1 after 200 ms");

  control_.fail("move", ErrorCode::kOutOfRange, "theta_o = 89: beyond max_theta_deg = 85");
  auto move = http().Post("/api/v1/move", auth(),
                          R"({"theta_i": 30, "phi_i": 0, "theta_o": 89, "phi_o": 180})", kJson);
  ASSERT_TRUE(move);
  EXPECT_EQ(move->status, 400);
  EXPECT_EQ(error_message(move), "theta_o = 89: beyond max_theta_deg = 85");

  control_.fail("submit", ErrorCode::kInvalidArgument,
                "glossy.toml:12: targets.grid.theta_i.step = -5: must be > 0");
  auto submit = http().Post("/api/v1/runs", auth(),
                            R"({"plan": "[targets]", "plan_name": "glossy.toml"})", kJson);
  ASSERT_TRUE(submit);
  EXPECT_EQ(submit->status, 400);
  EXPECT_EQ(error_message(submit), "glossy.toml:12: targets.grid.theta_i.step = -5: must be > 0");

  control_.fail("calibrate", ErrorCode::kInternal, "calibration: the impossible happened");
  auto calibrate = http().Post("/api/v1/calibrate", auth(), "", kJson);
  ASSERT_TRUE(calibrate);
  EXPECT_EQ(calibrate->status, 500);
  EXPECT_EQ(error_code(calibrate), "internal");
  expect_still_serving();
}

TEST_F(Server, AnExceptionInAHandlerIs500AndTheServerCarriesOn) {
  control_.throw_in("status");
  auto r = http().Get("/api/v1/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 500);
  EXPECT_EQ(error_code(r), "internal");
  EXPECT_THAT(error_message(r), HasSubstr("status exploded"));
  control_.throw_in("home");
  auto home = http().Post("/api/v1/home", auth(), "", kJson);
  ASSERT_TRUE(home);
  EXPECT_EQ(home->status, 500);
  EXPECT_THAT(error_message(home), HasSubstr("home exploded"));
  control_.throw_in("status", false);
  expect_still_serving();
}

class SmallLimit : public Server {
 protected:
  void SetUp() override {
    ServerOptions o;
    o.max_request_bytes = 2048;
    start(o);
  }
};

TEST_F(SmallLimit, BodiesOverTheLimitGet413AndTheServerCarriesOn) {
  const std::string big = R"({"plan": ")" + std::string(4096, 'x') + R"("})";
  auto r = http().Post("/api/v1/runs", auth(), big, kJson);
  ASSERT_TRUE(r) << httplib::to_string(r.error());
  EXPECT_EQ(r->status, 413);
  EXPECT_EQ(error_code(r), "too_large");
  EXPECT_THAT(error_message(r), HasSubstr("over the limit of 2048 bytes"));
  expect_still_serving();

  // A chunked body (no Content-Length) is counted as it arrives.
  httplib::Client chunked("127.0.0.1", server_->port());
  std::size_t sent = 0;
  auto c = chunked.Post(
      "/api/v1/runs", auth(),
      [&](std::size_t, httplib::DataSink& sink) {
        const std::string piece(512, 'y');
        if (sent < 8192) {
          sink.write(piece.data(), piece.size());
          sent += piece.size();
        } else {
          sink.done();
        }
        return true;
      },
      kJson);
  ASSERT_TRUE(c) << httplib::to_string(c.error());
  EXPECT_EQ(c->status, 413);
  // Just under the limit is read, and refused for what it says, not for its size.
  const std::string fits = R"({"plan": ")" + std::string(1900, 'x') + R"(", "x": 1})";
  auto ok = http().Post("/api/v1/runs", auth(), fits, kJson);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 400);
  EXPECT_THAT(error_message(ok), HasSubstr("body.x: unknown key"));
  expect_still_serving();
  EXPECT_TRUE(control_.calls().empty());
}

TEST_F(Server, MultipartBodiesAreRefused) {
  httplib::MultipartFormDataItems items = {{"plan", "[targets]", "", ""}};
  auto read_only = http().Post("/api/v1/runs", items);  // the read token
  ASSERT_TRUE(read_only);
  EXPECT_EQ(read_only->status, 403);
  httplib::Client c("127.0.0.1", server_->port());
  auto r = c.Post("/api/v1/runs", auth(), items);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_THAT(error_message(r), HasSubstr("multipart/form-data is not accepted"));
  expect_still_serving();
  EXPECT_TRUE(control_.calls().empty());
}

TEST_F(Server, SubmitPassesThePlanAndItsFiles) {
  auto r = http().Post("/api/v1/runs", auth(),
                       R"({"plan": "[targets]\nkind = \"list\"\nfile = \"lists/points.csv\"\n",
                           "plan_name": "brushed.toml",
                           "files": {"lists/points.csv": "theta_i,phi_i,theta_o,phi_o\n0,0,30,180\n"},
                           "allow_uncalibrated": true})",
                       kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201);
  const json j = body(r);
  EXPECT_EQ(j["run"], 3);
  EXPECT_EQ(j["targets"], 120);
  EXPECT_EQ(j["unreachable"], 4);
  EXPECT_DOUBLE_EQ(j["estimate_s"].get<double>(), 1800.5);
  EXPECT_EQ(j["queue_position"], 0);
  const engine::SubmitRequest got = control_.last_submit();
  EXPECT_EQ(got.plan_name, "brushed.toml");
  EXPECT_EQ(got.plan_text, "[targets]\nkind = \"list\"\nfile = \"lists/points.csv\"\n");
  ASSERT_EQ(got.files.size(), 1u);
  EXPECT_EQ(got.files.at("lists/points.csv"), "theta_i,phi_i,theta_o,phi_o\n0,0,30,180\n");
  EXPECT_TRUE(got.allow_uncalibrated);
  EXPECT_THAT(control_.calls(), ElementsAre("submit brushed.toml"));
}

TEST_F(Server, RunControlAnswersTheNewStatus) {
  control_.set_state(engine::EngineState::kRunning);
  auto pause = http().Post("/api/v1/pause", auth(), R"({"mode": "now"})", kJson);
  ASSERT_TRUE(pause);
  EXPECT_EQ(pause->status, 200);
  EXPECT_EQ(body(pause)["state"], "paused");
  auto again = http().Post("/api/v1/pause", auth(), "", kJson);  // mode defaults to boundary
  EXPECT_EQ(again->status, 409);
  EXPECT_EQ(error_message(again), "pause: the engine is paused, not running");
  auto resume = http().Post("/api/v1/resume", auth(), "{}", kJson);
  EXPECT_EQ(resume->status, 200);
  EXPECT_EQ(body(resume)["state"], "running");
  EXPECT_EQ(http().Post("/api/v1/continue", auth(), R"({"request": "op-7"})", kJson)->status, 200);
  EXPECT_EQ(http().Post("/api/v1/abort", auth(), "", kJson)->status, 200);
  EXPECT_EQ(http().Post("/api/v1/runs/12/abort", auth(), "", kJson)->status, 200);
  EXPECT_EQ(http().Post("/api/v1/reset", auth(), "", kJson)->status, 200);
  EXPECT_EQ(http()
                .Post("/api/v1/calibrate", auth(), R"({"instrument_name": "ref4-lab2"})", kJson)
                ->status,
            200);
  auto estop = http().Post("/api/v1/estop", auth(), "", kJson);
  EXPECT_EQ(estop->status, 200);
  EXPECT_EQ(body(estop)["state"], "faulted");
  EXPECT_EQ(body(estop)["fault"], "emergency stop");
  EXPECT_THAT(control_.calls(),
              ElementsAre("pause now", "pause boundary", "resume", "continue op-7", "abort",
                          "abort 12", "reset", "calibrate ref4-lab2", "estop"));
}

TEST_F(Server, MoveCaptureAndDevices) {
  auto angles = http().Post("/api/v1/move", auth(),
                            R"({"theta_i": 30, "phi_i": 0, "theta_o": 40, "phi_o": 180})", kJson);
  ASSERT_TRUE(angles);
  EXPECT_EQ(angles->status, 200);
  EXPECT_DOUBLE_EQ(body(angles)["joints"]["light"].get<double>(), 30);
  EXPECT_DOUBLE_EQ(body(angles)["joints"]["detector"].get<double>(), -40);
  auto joints =
      http().Post("/api/v1/move", auth(),
                  R"({"joints": {"light": 60, "detector": -20, "tilt": 5, "azimuth": 90}})", kJson);
  EXPECT_EQ(joints->status, 200);
  EXPECT_DOUBLE_EQ(body(joints)["joints"]["azimuth"].get<double>(), 90);
  auto both = http().Post(
      "/api/v1/move", auth(),
      R"({"theta_i": 30, "joints": {"light": 60, "detector": -20, "tilt": 5, "azimuth": 90}})",
      kJson);
  EXPECT_EQ(both->status, 400);
  EXPECT_THAT(error_message(both), HasSubstr("not both"));

  auto frame =
      http().Post("/api/v1/capture", auth(), R"({"exposure_us": 5000, "dark": true})", kJson);
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->status, 200);
  const json f = body(frame);
  EXPECT_DOUBLE_EQ(f["exposure_us"].get<double>(), 5000);
  EXPECT_EQ(f["width"], 1280);
  EXPECT_EQ(f["saturated"], 17);
  EXPECT_FALSE(f.contains("png"));
  auto png = http().Post("/api/v1/capture?format=png", auth(), "", kJson);
  ASSERT_TRUE(png);
  EXPECT_EQ(png->status, 200);
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(png->body.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  auto gif = http().Post("/api/v1/capture?format=gif", auth(), "", kJson);
  EXPECT_EQ(gif->status, 400);
  EXPECT_EQ(error_message(gif), R"(query.format = "gif": must be "json" or "png")");

  auto devices = http().Get("/api/v1/devices");
  ASSERT_TRUE(devices);
  EXPECT_EQ(devices->status, 200);
  const json d = body(devices)["devices"];
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0]["name"], "light");
  EXPECT_DOUBLE_EQ(d[0]["position_deg"].get<double>(), 30);
  EXPECT_EQ(d[0]["homed"], true);
  EXPECT_TRUE(d[1]["position_deg"].is_null());
  EXPECT_THAT(control_.calls(), ElementsAre("move angles 30 0 40 180", "move joints 60 -20 5 90",
                                            "capture 5000 dark", "capture 10000 lit", "devices"));
}

// Every route the server has (its own table, so a new route cannot be left out): without a
// token or with a wrong one 401, with the read token a GET is served and a POST refused
// (403) before anything reaches the engine, with the control token both are served.
TEST_F(Server, EveryRouteNeedsItsToken) {
  // The bodies the POST routes are tried with (valid ones: the engine, not the parser,
  // answers the control token's request).
  const std::map<std::string, std::string> bodies = {
      {"/api/v1/runs", R"({"plan": "x"})"},
      {"/api/v1/runs/{}/fit", "{}"},
      {"/api/v1/runs/{}/abort", ""},
      {"/api/v1/pause", R"({"mode": "boundary"})"},
      {"/api/v1/resume", ""},
      {"/api/v1/abort", ""},
      {"/api/v1/continue", R"({"request": "op-1"})"},
      {"/api/v1/estop", ""},
      {"/api/v1/reset", ""},
      {"/api/v1/home", ""},
      {"/api/v1/move", R"({"theta_i": 10, "phi_i": 0, "theta_o": 30, "phi_o": 180})"},
      {"/api/v1/capture", R"({"exposure_us": 1000})"},
      {"/api/v1/calibrate", "{}"},
  };
  std::string wrong = token_;
  wrong[0] = wrong[0] == 'a' ? 'b' : 'a';
  httplib::Client plain("127.0.0.1", server_->port());
  plain.set_read_timeout(std::chrono::seconds(20));
  const auto send = [&](const std::string& method, const std::string& path, const std::string& body,
                        const std::optional<std::string>& token) {
    httplib::Headers headers;
    if (token) headers.emplace("Authorization", "Bearer " + *token);
    if (method == "GET") {
      // The status as soon as the headers are in (an event stream does not end).
      int status = -1;
      (void)plain.Get(
          path, headers,
          [&](const httplib::Response& response) {
            status = response.status;
            return false;
          },
          [](const char*, std::size_t) { return false; });
      return status;
    }
    auto r = plain.Post(path, headers, body, kJson);
    return r ? r->status : -1;
  };
  const auto routes = ApiServer::route_table();
  ASSERT_GE(routes.size(), 19u);
  int gets = 0, posts = 0;
  for (const auto& [method, pattern] : routes) {
    std::string path = pattern;
    if (const auto at = path.find("{}"); at != std::string::npos) path.replace(at, 2, "1");
    std::string body;
    if (method == "POST") {
      const auto it = bodies.find(pattern);
      ASSERT_NE(it, bodies.end()) << "no body to try " << method << " " << pattern << " with";
      body = it->second;
    }
    const std::string what = method + " " + path;
    EXPECT_EQ(send(method, path, body, std::nullopt), 401) << what;
    EXPECT_EQ(send(method, path, body, wrong), 401) << what;
    const std::size_t calls = control_.calls().size();
    const int read = send(method, path, body, read_token_);
    if (method == "GET") {
      EXPECT_NE(read, 401) << what;
      EXPECT_NE(read, 403) << what;
      EXPECT_GT(read, 0) << what;
      ++gets;
    } else {
      EXPECT_EQ(read, 403) << what;
      EXPECT_EQ(control_.calls().size(), calls) << what << " reached the engine";
      ++posts;
    }
    const int control = send(method, path, body, token_);
    EXPECT_NE(control, 401) << what;
    EXPECT_NE(control, 403) << what;
    EXPECT_GT(control, 0) << what;
  }
  EXPECT_EQ(gets, 6);
  EXPECT_EQ(posts, 13);
}

// The Host header must name the server: a page of another site whose name resolves to
// 127.0.0.1 (DNS rebinding) sends its own name, and reads nothing even with a token.
TEST_F(Server, AHostThatIsNotTheServersIsMisdirected) {
  const auto status_with_host = [&](const std::string& host) {
    auto r = http().Get("/api/v1/status", {{"Host", host}});
    return r ? r->status : -1;
  };
  const std::string port = std::to_string(server_->port());
  EXPECT_EQ(status_with_host("127.0.0.1:" + port), 200);
  EXPECT_EQ(status_with_host("localhost:" + port), 200);
  EXPECT_EQ(status_with_host("LOCALHOST"), 200);
  EXPECT_EQ(status_with_host("[::1]:" + port), 200);
  auto evil = http().Get("/api/v1/status", {{"Host", "evil.example:" + port}});
  ASSERT_TRUE(evil);
  EXPECT_EQ(evil->status, 421);
  EXPECT_EQ(error_code(evil), "misdirected_request");
  EXPECT_THAT(error_message(evil), HasSubstr("Host \"evil.example\" is not a name of this server"));
  EXPECT_EQ(status_with_host("lab-gonio:" + port), 421);
  EXPECT_EQ(status_with_host("127.0.0.1.evil.example"), 421);
  // A POST with the control token is refused the same way, before it reaches the engine.
  httplib::Headers post_headers = auth();
  post_headers.emplace("Host", "evil.example");
  auto post = http().Post("/api/v1/home", post_headers, "", kJson);
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 421);
  EXPECT_TRUE(control_.calls().empty());

  // The names the configuration adds.
  server_->stop();
  ServerOptions o;
  o.host_names = {"lab-gonio", "Lab-Gonio.example.org", "192.0.2.7"};
  start(o);
  const std::string port2 = std::to_string(server_->port());
  EXPECT_EQ(status_with_host("lab-gonio:" + port2), 200);
  EXPECT_EQ(status_with_host("lab-gonio.EXAMPLE.org"), 200);
  EXPECT_EQ(status_with_host("192.0.2.7:" + port2), 200);
  EXPECT_EQ(status_with_host("lab-gonio.evil.example"), 421);
}

TEST(ServerOptionsTest, RefusesBadOptionsAndAPortInUse) {
  FakeControl control;
  ServerOptions o;
  o.token = "short";
  EXPECT_THAT(ApiServer(control, o).start().error().message, HasSubstr("token"));
  o.token = *generate_token();
  EXPECT_THAT(ApiServer(control, o).start().error().message, HasSubstr("read token: 0 characters"));
  o.read_token = o.token;
  EXPECT_THAT(ApiServer(control, o).start().error().message,
              HasSubstr("the read token is the control token"));
  o.read_token = *generate_token();
  o.max_event_streams = o.threads;
  EXPECT_THAT(ApiServer(control, o).start().error().message, HasSubstr("max_event_streams"));
  o.max_event_streams = 2;
  o.port = 0;
  ApiServer first(control, o);
  ASSERT_TRUE(first.start());
  o.port = first.port();
  ApiServer second(control, o);
  auto r = second.start();
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message,
              HasSubstr("cannot listen on http://127.0.0.1:" + std::to_string(first.port())));
  first.stop();
  first.stop();  // idempotent
}

}  // namespace
}  // namespace gonio::api::testing
