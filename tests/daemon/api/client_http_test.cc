// api::Client over loopback HTTP against a fake goniod (client_fake_daemon.h) that answers
// as docs/api.md says: the requests it sends (paths, bodies, the token on POSTs only), the
// daemon's errors kept with their status, a dead port, the event stream with reconnection,
// and wait_for_run end to end.
#include <gtest/gtest.h>
#include <httplib.h>

#include <atomic>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "client_fake_daemon.h"
#include "gonio/api/client.h"
#include "gonio/api/client_wait.h"

namespace {

using gonio::ErrorCode;
using gonio::api::Client;
using gonio::api::ClientOptions;
using gonio::api::RunOutcome;
using gonio::api::SseEvent;
using gonio::api::StreamTick;
using gonio::testing::FakeDaemon;
using gonio::testing::StateDir;
using nlohmann::json;

const json kIdle = {{"state", "idle"},    {"since", "2026-12-13T15:00:00.000Z"},
                    {"homed", true},      {"calibration", nullptr},
                    {"run", nullptr},     {"queue", json::array()},
                    {"waiting", nullptr}, {"suspended", nullptr},
                    {"fault", nullptr}};

struct Fixture : ::testing::Test {
  FakeDaemon daemon;
  StateDir state{daemon.url()};
  Client client() {
    ClientOptions o;
    o.state_dir = state.path();
    return Client(o);
  }
};

using ClientHttp = Fixture;

// Every request carries a token, the least that will do: a reading call the read token (the
// control token when the read token cannot be read), a call that changes something the
// control token, never the read token.
TEST_F(ClientHttp, RequestsCarryTheReadTokenToReadAndTheControlTokenToChange) {
  daemon.answer("GET", "/api/v1/status", 200, kIdle);
  daemon.answer("POST", "/api/v1/home", 200, kIdle);
  Client c = client();
  auto status = c.status();
  ASSERT_TRUE(status) << status.error().message;
  EXPECT_EQ(*status, kIdle);
  auto homed = c.home();
  ASSERT_TRUE(homed) << homed.error().message;
  auto gets = daemon.requests_to("GET", "/api/v1/status");
  auto posts = daemon.requests_to("POST", "/api/v1/home");
  ASSERT_EQ(gets.size(), 1u);
  ASSERT_EQ(posts.size(), 1u);
  EXPECT_EQ(gets[0].authorization, "Bearer " + state.read_token);
  EXPECT_EQ(posts[0].authorization, "Bearer " + state.token);
  EXPECT_EQ(posts[0].body, "");  // "an empty body unless shown"

  // Without the read token a read takes the control token.
  std::remove(state.dir.file("read-token").c_str());
  ASSERT_TRUE(c.status());
  gets = daemon.requests_to("GET", "/api/v1/status");
  ASSERT_EQ(gets.size(), 2u);
  EXPECT_EQ(gets[1].authorization, "Bearer " + state.token);

  // Without either, a read goes without one (the daemon's 401 says what is missing), and no
  // POST is sent.
  std::remove(state.dir.file("token").c_str());
  ASSERT_TRUE(c.status());
  gets = daemon.requests_to("GET", "/api/v1/status");
  ASSERT_EQ(gets.size(), 3u);
  EXPECT_EQ(gets[2].authorization, "");
  auto refused = c.home();
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::kRefused);
  EXPECT_NE(refused.error().message.find("/token"), std::string::npos) << refused.error().message;
  EXPECT_EQ(daemon.requests_to("POST", "/api/v1/home").size(), 1u);
}

TEST_F(ClientHttp, BodiesAndPathsAsDocsApiMdSays) {
  for (const char* path :
       {"/api/v1/pause", "/api/v1/continue", "/api/v1/move", "/api/v1/capture", "/api/v1/runs",
        "/api/v1/runs/3/fit", "/api/v1/runs/3/abort", "/api/v1/calibrate"})
    daemon.answer("POST", path, 200, json::object());
  daemon.answer_raw("GET", "/api/v1/runs/3/export", 200, "theta_i,phi_i,theta_o,phi_o,brdf\n",
                    "text/csv");
  daemon.answer("GET", "/api/v1/runs/3", 200, json{{"id", 3}});
  Client c = client();
  ASSERT_TRUE(c.pause(gonio::api::PauseMode::kNow));
  ASSERT_TRUE(c.pause(gonio::api::PauseMode::kBoundary));
  ASSERT_TRUE(c.continue_request("op-7"));
  ASSERT_TRUE(c.move(gonio::kinematics::DirectionPair{{30, 0}, {40, -180}}));
  ASSERT_TRUE(c.move(gonio::kinematics::Joints{30, -40, 5, 90}));
  gonio::api::CaptureRequest capture;
  capture.exposure_us = 2500;
  capture.dark = true;
  ASSERT_TRUE(c.capture(capture));
  ASSERT_TRUE(c.capture(gonio::api::CaptureRequest{}));
  gonio::api::SubmitRequest submit{"[sample]\n", "p.toml", {{"pts.csv", "a,b\n"}}, true};
  ASSERT_TRUE(c.submit(submit));
  ASSERT_TRUE(c.fit(3, "lambert+ggx", "log"));
  ASSERT_TRUE(c.abort_run(3));
  ASSERT_TRUE(c.calibrate("ref4-lab2"));
  ASSERT_TRUE(c.calibrate());
  ASSERT_TRUE(c.calibrate("", json{{"reflectance_factor", 0.95}}));
  ASSERT_TRUE(c.run(3, true));
  auto csv = c.export_run(3, {gonio::api::ExportFormat::kFit, "lambert+ggx", false});
  ASSERT_TRUE(csv);
  EXPECT_EQ(*csv, "theta_i,phi_i,theta_o,phi_o,brdf\n");
  ASSERT_TRUE(c.export_run(3, {gonio::api::ExportFormat::kCsv, "", true}));

  auto body = [](const gonio::testing::RecordedRequest& r) { return json::parse(r.body); };
  const auto pauses = daemon.requests_to("POST", "/api/v1/pause");
  ASSERT_EQ(pauses.size(), 2u);
  EXPECT_EQ(body(pauses[0]), (json{{"mode", "now"}}));
  EXPECT_EQ(body(pauses[1]), (json{{"mode", "boundary"}}));
  EXPECT_EQ(pauses[0].content_type, "application/json");
  EXPECT_EQ(body(daemon.requests_to("POST", "/api/v1/continue")[0]), (json{{"request", "op-7"}}));
  const auto moves = daemon.requests_to("POST", "/api/v1/move");
  ASSERT_EQ(moves.size(), 2u);
  EXPECT_EQ(body(moves[0]),
            (json{{"theta_i", 30.0}, {"phi_i", 0.0}, {"theta_o", 40.0}, {"phi_o", -180.0}}));
  EXPECT_EQ(
      body(moves[1]),
      (json{{"joints", {{"light", 30.0}, {"detector", -40.0}, {"tilt", 5.0}, {"azimuth", 90.0}}}}));
  const auto captures = daemon.requests_to("POST", "/api/v1/capture");
  ASSERT_EQ(captures.size(), 2u);
  EXPECT_EQ(body(captures[0]), (json{{"exposure_us", 2500.0}, {"dark", true}}));
  EXPECT_EQ(body(captures[1]), (json{{"dark", false}}));
  EXPECT_EQ(body(daemon.requests_to("POST", "/api/v1/runs")[0]),
            (json{{"plan", "[sample]\n"},
                  {"plan_name", "p.toml"},
                  {"files", {{"pts.csv", "a,b\n"}}},
                  {"allow_uncalibrated", true}}));
  EXPECT_EQ(body(daemon.requests_to("POST", "/api/v1/runs/3/fit")[0]),
            (json{{"model", "lambert+ggx"}, {"loss", "log"}}));
  EXPECT_EQ(daemon.requests_to("POST", "/api/v1/runs/3/abort")[0].body, "");
  const auto calibrations = daemon.requests_to("POST", "/api/v1/calibrate");
  ASSERT_EQ(calibrations.size(), 3u);
  EXPECT_EQ(body(calibrations[0]), (json{{"instrument_name", "ref4-lab2"}}));
  EXPECT_EQ(calibrations[1].body, "");
  EXPECT_EQ(body(calibrations[2]), (json{{"white_standard", {{"reflectance_factor", 0.95}}}}));
  EXPECT_EQ(daemon.queries_to("GET", "/api/v1/runs/3"),
            (std::vector<FakeDaemon::Query>{FakeDaemon::Query{{"targets", "1"}}}));
  // "+" travels percent-encoded and arrives as "+", not as a space.
  EXPECT_EQ(daemon.queries_to("GET", "/api/v1/runs/3/export"),
            (std::vector<FakeDaemon::Query>{{{"format", "fit"}, {"model", "lambert+ggx"}},
                                            {{"format", "csv"}, {"rejected", "1"}}}));
}

TEST_F(ClientHttp, TheDaemonsErrorKeepsItsMessageCodeAndStatus) {
  daemon.answer_error("POST", "/api/v1/pause", 409, "not_ready", "pause: the state is idle");
  daemon.answer_raw("GET", "/api/v1/devices", 500, "<html>oops</html>\nmore", "text/html");
  Client c = client();
  auto paused = c.pause(gonio::api::PauseMode::kBoundary);
  ASSERT_FALSE(paused);
  EXPECT_EQ(paused.error().message, "pause: the state is idle");
  EXPECT_EQ(paused.error().http_status, 409);
  EXPECT_EQ(paused.error().api_code, "not_ready");
  EXPECT_EQ(paused.error().code, ErrorCode::kNotReady);
  EXPECT_TRUE(paused.error().answered());

  auto devices = c.devices();
  ASSERT_FALSE(devices);
  EXPECT_EQ(devices.error().http_status, 500);
  EXPECT_EQ(devices.error().code, ErrorCode::kInternal);
  EXPECT_EQ(devices.error().message, "goniod at " + daemon.url() +
                                         ": GET /api/v1/devices answered HTTP 500 without an "
                                         "error object: <html>oops</html>");
  // An unknown route: the fake's 404, as goniod's.
  auto unknown = c.get_json("/api/v1/nothing");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().http_status, 404);
  EXPECT_EQ(unknown.error().api_code, "not_found");
}

TEST_F(ClientHttp, AnAnswerThatIsNotJsonIsAProtocolError) {
  daemon.answer_raw("GET", "/api/v1/status", 200, "state=idle", "text/plain");
  auto status = client().status();
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::kProtocol);
  EXPECT_EQ(status.error().http_status, 200);
  EXPECT_EQ(status.error().message,
            "GET /api/v1/status: the daemon's answer is not JSON: state=idle");
}

TEST(ClientHttpDead, ADeadPortIsConnectionRefusedNamingTheAddress) {
  ClientOptions o;
  o.url = "http://127.0.0.1:" + std::to_string(gonio::testing::unused_port());
  o.token_file = "/nonexistent/token";
  Client c(o);
  auto status = c.status();
  ASSERT_FALSE(status);
  EXPECT_FALSE(status.error().answered());
  EXPECT_EQ(status.error().code, ErrorCode::kIo);
  EXPECT_EQ(
      status.error().message,
      "goniod at " + o.url + ": connection refused (is it running? see `systemctl status goniod`)");
}

TEST_F(ClientHttp, APostWithoutAReadableTokenIsNotSent) {
  ClientOptions o;
  o.url = daemon.url();
  o.token_file = state.dir.file("no-token");
  daemon.answer("POST", "/api/v1/estop", 200, kIdle);
  auto stopped = Client(o).estop();
  ASSERT_FALSE(stopped);
  EXPECT_EQ(stopped.error().code, ErrorCode::kRefused);
  EXPECT_FALSE(stopped.error().answered());
  EXPECT_NE(stopped.error().message.find(o.token_file), std::string::npos);
  EXPECT_TRUE(daemon.requests_to("POST", "/api/v1/estop").empty());
}

TEST_F(ClientHttp, CapturePngIsTheBytesAndRefusesAnythingElse) {
  const std::string png("\x89PNG\r\n\x1a\n\0\0binary", 16);
  daemon.answer_raw("POST", "/api/v1/capture", 200, png, "image/png");
  auto frame = client().capture_png({});
  ASSERT_TRUE(frame) << frame.error().message;
  EXPECT_EQ(*frame, png);
  EXPECT_EQ(daemon.requests_to("POST", "/api/v1/capture")[0].query,
            (std::map<std::string, std::string>{{"format", "png"}}));
  daemon.answer("POST", "/api/v1/capture", 200, json{{"width", 1}});
  auto not_png = client().capture_png({});
  ASSERT_FALSE(not_png);
  EXPECT_EQ(not_png.error().code, ErrorCode::kProtocol);
}

TEST_F(ClientHttp, EventsAreReadAcrossReconnectionsWithLastEventId) {
  daemon.cut_streams_after(3);  // each connection ends after three events
  daemon.on_stream_connect([&](int connection) {
    if (connection == 1)
      for (int i = 1; i <= 5; ++i)
        daemon.publish("progress", {{"done", i}}, 3);
  });
  std::vector<std::string> ids;
  std::vector<StreamTick> ticks;
  gonio::api::EventStreamOptions o;
  o.reconnect_delay = std::chrono::milliseconds(20);
  auto followed = client().follow_events(
      o,
      [&](const SseEvent& e) {
        ids.push_back(e.id);
        const json data = json::parse(e.data);
        EXPECT_EQ(e.type, "progress");
        EXPECT_EQ(data["kind"], "progress");
        EXPECT_EQ(data["seq"], std::stoi(e.id));
        return ids.size() < 5;
      },
      [&](StreamTick t) {
        if (t != StreamTick::kData) ticks.push_back(t);
        return true;
      });
  ASSERT_TRUE(followed) << followed.error().message;
  EXPECT_EQ(ids, (std::vector<std::string>{"1", "2", "3", "4", "5"}));
  EXPECT_EQ(ticks, (std::vector<StreamTick>{StreamTick::kConnected, StreamTick::kDisconnected,
                                            StreamTick::kConnected}));
  const auto streams = daemon.requests_to("GET", "/api/v1/events");
  ASSERT_EQ(streams.size(), 2u);
  EXPECT_EQ(streams[0].last_event_id, "");
  EXPECT_EQ(streams[1].last_event_id, "3");
}

TEST_F(ClientHttp, EventsSinceAskForTheBacklog) {
  for (int i = 1; i <= 4; ++i)
    daemon.publish("log", {{"level", "info"}, {"line", "x"}});
  gonio::api::EventStreamOptions o;
  o.since = 2;
  std::vector<std::string> ids;
  auto followed = client().follow_events(o, [&](const SseEvent& e) {
    ids.push_back(e.id);
    return ids.size() < 2;
  });
  ASSERT_TRUE(followed);
  EXPECT_EQ(ids, (std::vector<std::string>{"3", "4"}));
  EXPECT_EQ(daemon.requests_to("GET", "/api/v1/events")[0].query,
            (std::map<std::string, std::string>{{"since", "2"}}));
}

TEST_F(ClientHttp, EventsEndOnAnErrorAnswerAndGiveUpOnADeadDaemon) {
  daemon.answer_error("GET", "/api/v1/events", 404, "not_found", "no route GET /api/v1/events");
  auto refused = client().follow_events({}, [](const SseEvent&) { return true; });
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().http_status, 404);

  ClientOptions dead;
  dead.url = "http://127.0.0.1:" + std::to_string(gonio::testing::unused_port());
  gonio::api::EventStreamOptions o;
  o.give_up_after = std::chrono::milliseconds(0);
  int disconnects = 0;
  auto gone = Client(dead).follow_events(
      o, [](const SseEvent&) { return true; },
      [&](StreamTick t) {
        disconnects += t == StreamTick::kDisconnected;
        return true;
      });
  ASSERT_FALSE(gone);
  EXPECT_FALSE(gone.error().answered());
  EXPECT_EQ(gone.error().message.rfind("goniod at " + dead.url + ": connection refused", 0), 0u)
      << gone.error().message;
  EXPECT_NE(gone.error().message.find("(no connection for "), std::string::npos);
  EXPECT_EQ(disconnects, 0);  // given up at the first failure: no reconnection tried
}

// wait_for_run against the fake: the outcome, the lines, the polls.
struct WaitFixture : Fixture {
  json run_json(const std::string& run_state, int done) {
    return {{"id", 7}, {"state", run_state}, {"done", done}, {"targets", 4}, {"failed", 0}};
  }
  gonio::api::WaitOptions fast() {
    gonio::api::WaitOptions o;
    o.reconnect_delay = std::chrono::milliseconds(20);
    o.poll_only_interval = std::chrono::milliseconds(20);
    o.give_up_after = std::chrono::seconds(2);
    return o;
  }
};

TEST_F(WaitFixture, FinishedFromTheEvents) {
  // The poll on connection sees the run queued; the fetch after the end sees it finished.
  std::atomic<int> fetches{0};
  daemon.handle("GET", "/api/v1/runs/7", [&](const httplib::Request&, httplib::Response& res) {
    res.set_content((++fetches == 1 ? run_json("created", 0) : run_json("finished", 4)).dump(),
                    "application/json");
  });
  daemon.answer("GET", "/api/v1/status", 200, kIdle);
  daemon.on_stream_connect([&](int) {
    daemon.publish("run", {{"event", "started"}, {"id", 7}, {"uuid", "u"}}, 7);
    daemon.publish("progress", {{"done", 4}, {"targets", 4}}, 7);
    daemon.publish("run", {{"event", "finished"}, {"id", 7}, {"uuid", "u"}}, 7);
  });
  std::vector<std::string> lines;
  int events = 0;
  Client c = client();
  auto waited = gonio::api::wait_for_run(
      c, 7, fast(), [&](const std::string& l) { lines.push_back(l); },
      [&](const json&) { ++events; });
  ASSERT_TRUE(waited) << waited.error().message;
  EXPECT_EQ(waited->outcome, RunOutcome::kFinished);
  EXPECT_EQ(waited->run["state"], "finished");
  EXPECT_EQ(events, 3);
  EXPECT_EQ(fetches.load(), 2);
  EXPECT_EQ(lines, (std::vector<std::string>{"2026-12-13T15:00:00.000Z run 7 started",
                                             "2026-12-13T15:00:00.000Z run 7 finished",
                                             "run 7: 4/4 targets done, 0 failed"}));
}

TEST_F(WaitFixture, AbortedFromThePollWhenTheEventWasMissed) {
  // The run ended before the stream connected: the poll on connection sees it.
  daemon.answer("GET", "/api/v1/runs/7", 200, run_json("aborted", 2));
  daemon.answer("GET", "/api/v1/status", 200, kIdle);
  std::vector<std::string> lines;
  Client c = client();
  auto waited =
      gonio::api::wait_for_run(c, 7, fast(), [&](const std::string& l) { lines.push_back(l); });
  ASSERT_TRUE(waited) << waited.error().message;
  EXPECT_EQ(waited->outcome, RunOutcome::kAborted);
  EXPECT_EQ(lines, (std::vector<std::string>{"run 7 aborted: 2/4 targets done, 0 failed"}));
}

TEST_F(WaitFixture, AReplayedFaultDoesNotEndTheWaitButAFaultedDaemonDoes) {
  daemon.set_backlog_for_new_streams(true);
  daemon.publish("fault", {{"reason", "old fault, cleared since"}});
  daemon.answer("GET", "/api/v1/runs/7", 200, run_json("running", 1));
  daemon.answer("GET", "/api/v1/status", 200, kIdle);
  std::atomic<int> polls{0};
  daemon.handle("GET", "/api/v1/status", [&](const httplib::Request&, httplib::Response& res) {
    json s = kIdle;
    // The first two polls (on connection, after the replayed fault) see the daemon idle;
    // the one after the new fault sees it faulted.
    if (++polls >= 3) {
      s["state"] = "faulted";
      s["fault"] = "axis tilt: following error";
    }
    res.set_content(s.dump(), "application/json");
  });
  daemon.on_stream_connect([&](int) {
    daemon.publish("fault", {{"reason", "axis tilt: following error"}});
  });
  Client c = client();
  auto waited = gonio::api::wait_for_run(c, 7, fast(), {});
  ASSERT_TRUE(waited) << waited.error().message;
  EXPECT_EQ(waited->outcome, RunOutcome::kFaulted);
  EXPECT_EQ(waited->reason, "axis tilt: following error");
  EXPECT_EQ(polls.load(), 3);
}

TEST_F(WaitFixture, WithoutAnEventStreamItPolls) {
  daemon.answer_error("GET", "/api/v1/events", 404, "not_found", "no route");
  std::atomic<int> polls{0};
  daemon.handle("GET", "/api/v1/runs/7", [&](const httplib::Request&, httplib::Response& res) {
    res.set_content(run_json(++polls < 3 ? "running" : "finished", polls).dump(),
                    "application/json");
  });
  daemon.answer("GET", "/api/v1/status", 200, kIdle);
  Client c = client();
  auto waited = gonio::api::wait_for_run(c, 7, fast(), {});
  ASSERT_TRUE(waited) << waited.error().message;
  EXPECT_EQ(waited->outcome, RunOutcome::kFinished);
  EXPECT_EQ(polls.load(), 3);
}

TEST_F(WaitFixture, AnUnknownRunIsTheDaemonsError) {
  daemon.answer_error("GET", "/api/v1/runs/7", 404, "not_found", "run 7: no such run");
  Client c = client();
  auto waited = gonio::api::wait_for_run(c, 7, fast(), {});
  ASSERT_FALSE(waited);
  EXPECT_EQ(waited.error().http_status, 404);
  EXPECT_EQ(waited.error().message, "run 7: no such run");
}

TEST_F(WaitFixture, ADaemonGoneForGoodIsUnreachableAfterTheRetryTime) {
  daemon.answer("GET", "/api/v1/runs/7", 200, run_json("running", 1));
  daemon.answer("GET", "/api/v1/status", 200, kIdle);
  daemon.on_stream_connect([&](int) { daemon.publish_raw(": keep-alive\n\n"); });
  daemon.cut_streams_after(0);
  Client c = client();
  std::thread stopper([&] {
    gonio::testing::wait_until([&] { return daemon.stream_connections() >= 1; },
                               std::chrono::seconds(10));
    daemon.stop();
  });
  auto o = fast();
  o.give_up_after = std::chrono::milliseconds(300);
  auto waited = gonio::api::wait_for_run(c, 7, o, {});
  stopper.join();
  ASSERT_FALSE(waited);
  EXPECT_FALSE(waited.error().answered());
  EXPECT_NE(waited.error().message.find("(no connection for "), std::string::npos)
      << waited.error().message;
}

}  // namespace
