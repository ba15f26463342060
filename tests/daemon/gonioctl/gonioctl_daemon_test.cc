// gonioctl as a process against a fake goniod (tests/api/client_fake_daemon.h) that answers
// as docs/api.md says and records the requests: the token on POSTs, the bodies, the exit
// codes of docs/gonioctl.md (0, 1 refused, 2 bad command line, 3 aborted, 4 faulted, 5
// unreachable), submit with a list plan's file, submit --wait, watch, --json output.
#include <gtest/gtest.h>
#include <httplib.h>

#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "client_fake_daemon.h"
#include "plan_texts.h"
#include "test_env.h"

namespace {

using gonio::testing::FakeDaemon;
using gonio::testing::program_path;
using gonio::testing::read_file;
using gonio::testing::source_path;
using gonio::testing::SplitResult;
using gonio::testing::StateDir;
using nlohmann::json;

const json kRunning = json::parse(R"({
  "state": "running", "since": "2026-12-13T15:01:02.345Z", "homed": true, "calibration": null,
  "run": {"id": 3, "uuid": "u", "sample": "glossy-1", "targets": 120, "done": 37, "failed": 0,
          "current": {"target": 37, "stage": "expose", "theta_i": 30, "phi_i": 0,
                      "theta_o": 40, "phi_o": 180,
                      "joints": {"light": 30, "detector": -40, "tilt": 0, "azimuth": 0}},
          "elapsed_s": 512.3, "eta_s": 1210.0},
  "queue": [], "waiting": null, "suspended": null, "fault": null})");

json idle() {
  json s = kRunning;
  s["state"] = "idle";
  s["run"] = nullptr;
  return s;
}

const json kSubmitted = {{"run", 7},
                         {"uuid", "u7"},
                         {"targets", 4},
                         {"unreachable", 0},
                         {"unreachable_report", ""},
                         {"estimate_s", 12.4},
                         {"queue_position", 0}};

struct Gonioctl : ::testing::Test {
  FakeDaemon daemon;
  StateDir state{daemon.url()};

  SplitResult run(std::vector<std::string> args,
                  const std::map<std::string, std::string>& env = {}) {
    std::vector<std::string> argv = {program_path("gonioctl")};
    argv.insert(argv.end(), args.begin(), args.end());
    if (env.empty()) {
      argv.push_back("--state-dir");
      argv.push_back(state.path());
    }
    return gonio::testing::run_split(argv, env);
  }
  json body_of(const std::string& method, const std::string& path, std::size_t i = 0) {
    const auto r = daemon.requests_to(method, path);
    if (r.size() <= i) {
      ADD_FAILURE() << "no request " << i << " to " << method << " " << path;
      return json();
    }
    return r[i].body.empty() ? json() : json::parse(r[i].body);
  }
  // GET /runs/7: `first` for the first `n` fetches, then `then`.
  void run7(const std::string& first, int n, const std::string& then) {
    auto count = std::make_shared<std::atomic<int>>(0);
    daemon.handle("GET", "/api/v1/runs/7",
                  [count, first, n, then](const httplib::Request&, httplib::Response& res) {
                    const bool early = ++*count <= n;
                    res.set_content(json{{"id", 7},
                                         {"state", early ? first : then},
                                         {"targets", 4},
                                         {"done", early ? 0 : 4},
                                         {"failed", 0}}
                                        .dump(),
                                    "application/json");
                  });
  }
};

TEST_F(Gonioctl, StatusNeedsOnlyTheReadTokenAndPrintsJsonOrText) {
  std::remove(state.dir.file("token").c_str());
  daemon.answer("GET", "/api/v1/status", 200, kRunning);
  auto r = run({"status", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto asked = daemon.requests_to("GET", "/api/v1/status");
  ASSERT_EQ(asked.size(), 1u);
  EXPECT_EQ(asked[0].authorization, "Bearer " + state.read_token);
  EXPECT_EQ(json::parse(r.out), kRunning);
  EXPECT_EQ(r.err, "");
  r = run({"status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("goniod at " + daemon.url() +
                            ": running since 2026-12-13T15:01:02.345Z, "
                            "homed, no calibration\n"
                            "run 3 (glossy-1): 37/120 targets done",
                        0),
            0u)
      << r.out;
  for (const auto& req : daemon.requests())
    EXPECT_EQ(req.authorization, "Bearer " + state.read_token);
}

TEST_F(Gonioctl, TheStateDirMayComeFromTheEnvironment) {
  daemon.answer("GET", "/api/v1/status", 200, kRunning);
  auto r = run({"--json", "status"}, {{"GONIOD_STATE_DIR", state.path()}});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["state"], "running");
}

TEST_F(Gonioctl, PostsCarryTheTokenAndTheBodiesOfDocsApiMd) {
  for (const char* path :
       {"/api/v1/pause", "/api/v1/resume", "/api/v1/abort", "/api/v1/runs/5/abort",
        "/api/v1/continue", "/api/v1/estop", "/api/v1/reset", "/api/v1/home", "/api/v1/calibrate"})
    daemon.answer("POST", path, 200, kRunning);
  daemon.answer("POST", "/api/v1/move", 200,
                {{"joints", {{"light", 30}, {"detector", -40}, {"tilt", 0}, {"azimuth", 0}}}});
  daemon.answer("POST", "/api/v1/capture", 200,
                {{"exposure_us", 2500},
                 {"monitor_a", 0.001},
                 {"width", 1280},
                 {"height", 1024},
                 {"min_dn", 3},
                 {"max_dn", 4000},
                 {"mean_dn", 1000},
                 {"saturated", 0},
                 {"utc", "t"}});
  const std::vector<std::vector<std::string>> commands = {
      {"pause"},
      {"pause", "--now"},
      {"resume"},
      {"abort"},
      {"abort", "5"},
      {"continue", "op-9"},
      {"estop"},
      {"reset"},
      {"home"},
      {"calibrate", "--instrument-name", "ref4-lab2"},
      {"calibrate", "--reflectance", "0.952", "--reflectance-sigma", "0.0024", "--standard-serial",
       "SRS-95-0417", "--certificate-date", "2026-03-01"},
      {"move", "30", "0", "40", "-180"},
      {"move", "--joints", "30", "-40", "0", "0"},
      {"capture", "--exposure-us", "2500", "--dark"},
      {"capture"}};
  for (const auto& c : commands) {
    auto r = run(c);
    EXPECT_EQ(r.exit_code, 0) << c[0] << ": " << r.err;
  }
  for (const auto& req : daemon.requests())
    EXPECT_EQ(req.authorization, "Bearer " + state.token) << req.path;
  EXPECT_EQ(body_of("POST", "/api/v1/pause", 0), (json{{"mode", "boundary"}}));
  EXPECT_EQ(body_of("POST", "/api/v1/pause", 1), (json{{"mode", "now"}}));
  EXPECT_EQ(body_of("POST", "/api/v1/continue"), (json{{"request", "op-9"}}));
  EXPECT_EQ(body_of("POST", "/api/v1/calibrate"), (json{{"instrument_name", "ref4-lab2"}}));
  EXPECT_EQ(body_of("POST", "/api/v1/calibrate", 1),
            (json{{"white_standard",
                   {{"reflectance_factor", 0.952},
                    {"reflectance_factor_sigma", 0.0024},
                    {"serial", "SRS-95-0417"},
                    {"certificate_date", "2026-03-01"}}}}));
  EXPECT_EQ(body_of("POST", "/api/v1/move", 0),
            (json{{"theta_i", 30.0}, {"phi_i", 0.0}, {"theta_o", 40.0}, {"phi_o", -180.0}}));
  EXPECT_EQ(
      body_of("POST", "/api/v1/move", 1),
      (json{{"joints", {{"light", 30.0}, {"detector", -40.0}, {"tilt", 0.0}, {"azimuth", 0.0}}}}));
  EXPECT_EQ(body_of("POST", "/api/v1/capture", 0), (json{{"exposure_us", 2500.0}, {"dark", true}}));
  EXPECT_EQ(body_of("POST", "/api/v1/capture", 1), (json{{"dark", false}}));
  for (const char* path : {"/api/v1/resume", "/api/v1/abort", "/api/v1/runs/5/abort",
                           "/api/v1/estop", "/api/v1/reset", "/api/v1/home"}) {
    ASSERT_EQ(daemon.requests_to("POST", path).size(), 1u) << path;
    EXPECT_EQ(daemon.requests_to("POST", path)[0].body, "") << path;
  }
}

TEST_F(Gonioctl, ARefusalIsExit1WithTheDaemonsMessageOnOneLine) {
  daemon.answer_error("POST", "/api/v1/pause", 409, "not_ready",
                      "pause: not while idle (nothing runs)");
  auto r = run({"pause"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "gonioctl: pause: not while idle (nothing runs)\n");
  EXPECT_EQ(r.out, "");
  r = run({"pause", "--json"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(json::parse(r.out), (json{{"error",
                                       {{"code", "not_ready"},
                                        {"message", "pause: not while idle (nothing runs)"},
                                        {"http_status", 409}}},
                                      {"exit_code", 1}}));
}

TEST_F(Gonioctl, ADaemonThatCannotBeReachedIsExit5) {
  const std::string url = "http://127.0.0.1:" + std::to_string(gonio::testing::unused_port());
  auto r = gonio::testing::run_split({program_path("gonioctl"), "--url", url, "status"});
  EXPECT_EQ(r.exit_code, 5);
  EXPECT_EQ(r.err, "gonioctl: goniod at " + url +
                       ": connection refused (is it running? see `systemctl status goniod`)\n");
  gonio::testing::TempDir empty;
  r = gonio::testing::run_split({program_path("gonioctl"), "runs", "--state-dir", empty.path()});
  EXPECT_EQ(r.exit_code, 5);
  EXPECT_NE(r.err.find("cannot read " + empty.file("endpoint")), std::string::npos) << r.err;
}

TEST_F(Gonioctl, WithoutAReadableTokenNothingIsSentAndTheExitIs1) {
  std::remove(state.dir.file("token").c_str());
  daemon.answer("POST", "/api/v1/estop", 200, kRunning);
  auto r = run({"estop"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cannot read " + state.dir.file("token")), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--token-file"), std::string::npos) << r.err;
  EXPECT_TRUE(daemon.requests_to("POST", "/api/v1/estop").empty());
}

TEST_F(Gonioctl, MalformedCommandLinesAreExit2AndSendNothing) {
  const std::vector<std::vector<std::string>> bad = {
      {"frobnicate"},
      {"move", "1", "2", "3"},
      {"move", "1", "2", "3", "4", "--joints", "1", "2", "3", "4"},
      {"export", "3", "--format", "merl"},
      {"export", "3", "--format", "xml"},
      {"export", "3", "--format", "csv", "--model", "ggx"},
      {"show"},
      {"show", "x"},
      {"watch", "0"},
      {"--url", "ftp://127.0.0.1:1", "status"},
      {"capture", "--exposure-us", "-5"},
      {}};
  for (const auto& args : bad) {
    auto r = run(args);
    EXPECT_EQ(r.exit_code, 2) << (args.empty() ? "(none)" : args[0]) << ": " << r.err;
    EXPECT_FALSE(r.err.empty());
  }
  EXPECT_TRUE(daemon.requests().empty());
}

TEST_F(Gonioctl, SubmitSendsThePlanAndTheFileAListPlanNames) {
  daemon.answer("POST", "/api/v1/runs", 201, kSubmitted);
  const std::string plan = source_path("examples/plans/brushed-list.toml");
  auto r = run({"submit", plan});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "run 7 submitted: 4 targets, 0 unreachable, estimated 12s\nit starts now\n");
  EXPECT_EQ(
      body_of("POST", "/api/v1/runs"),
      (json{{"plan", read_file(plan)},
            {"plan_name", "brushed-list.toml"},
            {"allow_uncalibrated", false},
            {"files",
             {{"brushed-list.csv", read_file(source_path("examples/plans/brushed-list.csv"))}}}}));
  // A grid plan names no file; --json prints the daemon's answer.
  r = run({"submit", source_path("examples/plans/isotropic-grid.toml"), "--allow-uncalibrated",
           "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out), kSubmitted);
  const json grid = body_of("POST", "/api/v1/runs", 1);
  EXPECT_FALSE(grid.contains("files"));
  EXPECT_EQ(grid["allow_uncalibrated"], true);
  EXPECT_EQ(grid["plan_name"], "isotropic-grid.toml");
  EXPECT_EQ(daemon.requests_to("POST", "/api/v1/runs")[1].authorization, "Bearer " + state.token);
}

// A list plan whose file is named with a folder: the file travels under the name the plan
// uses, not under the client's path to it.
const std::string kListPlan =
    gonio::testing::plan_sample("t-1", "tester", "along the notch", false) +
    gonio::testing::plan_targets("list", "file = \"./data/pts.csv\"\n");

TEST_F(Gonioctl, AListFileTravelsUnderTheNameThePlanUses) {
  daemon.answer("POST", "/api/v1/runs", 201, kSubmitted);
  gonio::testing::TempDir dir;
  std::filesystem::create_directory(dir.file("data"));
  const std::string csv = "theta_i,phi_i,theta_o,phi_o\n30,0,40,180\n";
  gonio::testing::write_file(dir.file("plan.toml"), kListPlan);
  gonio::testing::write_file(dir.file("data/pts.csv"), csv);
  auto r = run({"submit", dir.file("plan.toml")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(body_of("POST", "/api/v1/runs")["files"], (json{{"./data/pts.csv", csv}}));
}

TEST_F(Gonioctl, AListFileThatIsNotUtf8IsRefusedBeforeAnythingIsSent) {
  gonio::testing::TempDir dir;
  std::filesystem::create_directory(dir.file("data"));
  gonio::testing::write_file(dir.file("plan.toml"), kListPlan);
  gonio::testing::write_file(dir.file("data/pts.csv"),
                             "# measured by J\xf6rg\ntheta_i,phi_i,theta_o,phi_o\n30,0,40,180\n");
  auto r = run({"submit", dir.file("plan.toml")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err.rfind("gonioctl: POST /api/v1/runs: the request holds text that is not UTF-8", 0),
            0u)
      << r.err;
  EXPECT_TRUE(daemon.requests().empty());
}

TEST_F(Gonioctl, ABadPlanIsRefusedBeforeAnythingIsSent) {
  gonio::testing::TempDir dir;
  const std::string path = dir.file("plan.toml");
  gonio::testing::write_file(path, "format_version = 1\n[sample]\nid = \"x\"\n");
  auto r = run({"submit", path});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err.rfind("gonioctl: " + path, 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_TRUE(daemon.requests().empty());
}

TEST_F(Gonioctl, SubmitWaitExits0WhenTheRunFinishes) {
  daemon.answer("POST", "/api/v1/runs", 201, kSubmitted);
  daemon.answer("GET", "/api/v1/status", 200, idle());
  run7("created", 1, "finished");
  daemon.on_stream_connect([&](int) {
    daemon.publish("run", {{"event", "started"}, {"id", 7}, {"uuid", "u7"}}, 7);
    daemon.publish("progress", {{"done", 4}, {"targets", 4}}, 7);
    daemon.publish("run", {{"event", "finished"}, {"id", 7}, {"uuid", "u7"}}, 7);
  });
  auto r = run({"submit", source_path("examples/plans/isotropic-grid.toml"), "--wait"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out,
            "run 7 submitted: 4 targets, 0 unreachable, estimated 12s\nit starts now\n"
            "2026-12-13T15:00:00.000Z run 7 started\n"
            "2026-12-13T15:00:00.000Z run 7 finished\n"
            "run 7: 4/4 targets done, 0 failed\n");
}

TEST_F(Gonioctl, SubmitWaitExits3WhenTheRunIsAborted) {
  daemon.answer("POST", "/api/v1/runs", 201, kSubmitted);
  daemon.answer("GET", "/api/v1/status", 200, idle());
  run7("running", 1, "aborted");
  daemon.on_stream_connect([&](int) {
    daemon.publish("state", {{"from", "running"}, {"to", "aborting"}, {"reason", "abort"}});
    daemon.publish("run", {{"event", "aborted"}, {"id", 7}, {"uuid", "u7"}}, 7);
  });
  auto r = run({"submit", source_path("examples/plans/isotropic-grid.toml"), "--wait", "--json"});
  ASSERT_EQ(r.exit_code, 3) << r.err;
  const json j = json::parse(r.out);  // one document; the lines went to stderr
  EXPECT_EQ(j["outcome"], "aborted");
  EXPECT_EQ(j["exit_code"], 3);
  EXPECT_EQ(j["submitted"], kSubmitted);
  EXPECT_EQ(j["run"]["state"], "aborted");
  EXPECT_NE(r.err.find("run 7 aborted"), std::string::npos) << r.err;
}

TEST_F(Gonioctl, SubmitWaitExits4WhenTheInstrumentFaults) {
  daemon.answer("POST", "/api/v1/runs", 201, kSubmitted);
  run7("running", 100, "running");
  auto polls = std::make_shared<std::atomic<int>>(0);
  daemon.handle("GET", "/api/v1/status", [polls](const httplib::Request&, httplib::Response& res) {
    json s = kRunning;
    if (++*polls > 1) {
      s["state"] = "faulted";
      s["fault"] = "axis tilt: following error";
    }
    res.set_content(s.dump(), "application/json");
  });
  daemon.on_stream_connect([&](int) {
    daemon.publish("fault", {{"reason", "axis tilt: following error"}});
  });
  auto r = run({"submit", source_path("examples/plans/isotropic-grid.toml"), "--wait"});
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_NE(r.out.find("run 7: the instrument faulted: axis tilt: following error"),
            std::string::npos)
      << r.out;
}

TEST_F(Gonioctl, SubmitWaitExits5WhenTheDaemonIsGoneForTheRetryTime) {
  daemon.answer("POST", "/api/v1/runs", 201, kSubmitted);
  daemon.answer("GET", "/api/v1/status", 200, idle());
  run7("running", 100, "running");
  std::thread stopper([&] {
    gonio::testing::wait_until([&] { return daemon.stream_connections() >= 1; },
                               std::chrono::seconds(30));
    daemon.stop();
  });
  auto r = run(
      {"submit", source_path("examples/plans/isotropic-grid.toml"), "--wait", "--retry-for", "1"});
  stopper.join();
  EXPECT_EQ(r.exit_code, 5) << r.out << r.err;
  EXPECT_NE(r.err.find("connection refused"), std::string::npos) << r.err;
}

TEST_F(Gonioctl, ContinueAnswersTheWaitingRequestOrSaysNoneWaits) {
  json waiting = kRunning;
  waiting["state"] = "paused";
  waiting["waiting"] = {{"id", "op-7"},
                        {"what", "mount:white_standard"},
                        {"message", "mount the white reference"},
                        {"since", "t"}};
  daemon.answer("GET", "/api/v1/status", 200, waiting);
  daemon.answer("POST", "/api/v1/continue", 200, kRunning);
  auto r = run({"continue"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "request op-7 continued; goniod is running\n");
  EXPECT_EQ(body_of("POST", "/api/v1/continue"), (json{{"request", "op-7"}}));

  daemon.answer("GET", "/api/v1/status", 200, idle());
  r = run({"continue"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "gonioctl: continue: nothing is waiting for the operator (goniod is idle)\n");
  EXPECT_EQ(daemon.requests_to("POST", "/api/v1/continue").size(), 1u);
}

TEST_F(Gonioctl, ExportToStdoutOrAFile) {
  const std::string csv =
      "# gonio samples format_version=1\ntheta_i,phi_i,theta_o,phi_o,brdf\n0,0,10,180,0.3\n";
  const std::string merl("MERL\0\x01\x02\xff", 8);
  daemon.handle("GET", "/api/v1/runs/3/export",
                [&](const httplib::Request& req, httplib::Response& res) {
                  if (req.get_param_value("format") == "merl")
                    res.set_content(merl, "application/octet-stream");
                  else
                    res.set_content(csv, "text/csv");
                });
  auto r = run({"export", "3", "--format", "csv", "--rejected"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, csv);
  gonio::testing::TempDir out;
  r = run({"export", "3", "--format", "merl", "--model", "lambert+ggx", "-o", out.file("m.binary"),
           "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(out.file("m.binary")), merl);
  EXPECT_EQ(json::parse(r.out),
            (json{{"run", 3}, {"format", "merl"}, {"file", out.file("m.binary")}, {"bytes", 8}}));
  EXPECT_EQ(daemon.queries_to("GET", "/api/v1/runs/3/export"),
            (std::vector<FakeDaemon::Query>{{{"format", "csv"}, {"rejected", "1"}},
                                            {{"format", "merl"}, {"model", "lambert+ggx"}}}));
}

TEST_F(Gonioctl, CaptureWritesTheFrameThatCame) {
  const std::string png("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
  daemon.answer_raw("POST", "/api/v1/capture", 200, png, "image/png");
  gonio::testing::TempDir out;
  auto r = run({"capture", "-o", out.file("frame.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(out.file("frame.png")), png);
  EXPECT_EQ(r.out, "wrote " + out.file("frame.png") + " (16 bytes, 16-bit PNG)\n");
  EXPECT_EQ(daemon.requests_to("POST", "/api/v1/capture")[0].query,
            (std::map<std::string, std::string>{{"format", "png"}}));
}

TEST_F(Gonioctl, WatchPrintsALinePerChangeAndEndsWithTheRun) {
  auto fetches = std::make_shared<std::atomic<int>>(0);
  daemon.handle("GET", "/api/v1/status",
                [fetches](const httplib::Request&, httplib::Response& res) {
                  json s = kRunning;
                  const int n = ++*fetches;
                  s["run"]["done"] = std::min(37 + n, 120);
                  res.set_content(s.dump(), "application/json");
                });
  auto run_fetches = std::make_shared<std::atomic<int>>(0);
  daemon.handle("GET", "/api/v1/runs/3",
                [run_fetches](const httplib::Request&, httplib::Response& res) {
                  res.set_content(json{{"id", 3},
                                       {"state", ++*run_fetches == 1 ? "running" : "aborted"},
                                       {"targets", 120},
                                       {"done", 40},
                                       {"failed", 0}}
                                      .dump(),
                                  "application/json");
                });
  daemon.on_stream_connect([&](int) {
    daemon.publish("log", {{"level", "info"}, {"line", "ignored"}});
    daemon.publish("run", {{"event", "aborted"}, {"id", 3}, {"uuid", "u"}}, 3);
  });
  auto r = run({"watch"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  // Not a terminal: plain lines, no redrawing.
  EXPECT_EQ(r.out.find('\r'), std::string::npos);
  EXPECT_EQ(r.out.rfind("run 3: 38/120 done, 0 failed (31%), ETA 20m10s, target 37 θ_i 30 φ_i 0 "
                        "θ_o 40 φ_o 180 expose, running\n",
                        0),
            0u)
      << r.out;
  EXPECT_NE(r.out.find("2026-12-13T15:00:00.000Z run 3 aborted\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("run 3: 40/120 targets done, 0 failed\n"), std::string::npos) << r.out;
}

TEST_F(Gonioctl, WatchWithNothingToWatch) {
  daemon.answer("GET", "/api/v1/status", 200, idle());
  auto r = run({"watch"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "nothing to watch: goniod is idle, with no run current or queued\n");
}

TEST_F(Gonioctl, RunsShowDevicesAndFit) {
  daemon.answer("GET", "/api/v1/runs", 200,
                {{"runs",
                  {{{"id", 3},
                    {"state", "finished"},
                    {"sample", "w"},
                    {"targets", 5},
                    {"done", 5},
                    {"failed", 0},
                    {"created", "c"},
                    {"finished", "f"}}}}});
  daemon.answer("GET", "/api/v1/runs/3", 200,
                {{"id", 3},
                 {"uuid", "u"},
                 {"state", "finished"},
                 {"sample", "w"},
                 {"operator", "o"},
                 {"targets", 5},
                 {"done", 5},
                 {"failed", 0},
                 {"calibration", nullptr},
                 {"created", "c"},
                 {"started", "s"},
                 {"finished", "f"},
                 {"target_list",
                  {{{"index", 0},
                    {"state", "done"},
                    {"attempts", 1},
                    {"error", ""},
                    {"theta_i", 0},
                    {"phi_i", 0},
                    {"theta_o", 10},
                    {"phi_o", 180},
                    {"started", "s0"},
                    {"committed", "c0"}}}}});
  daemon.answer("GET", "/api/v1/devices", 200, {{"devices", json::array()}});
  daemon.answer(
      "POST", "/api/v1/runs/3/fit", 200,
      {{"model", "lambert"},
       {"params", {{"kd", 0.9}}},
       {"stderr", {{"kd", 0.01}}},
       {"metrics", {{"n", 5}, {"rmse", 0.1}, {"log_rmse", 0.2}, {"max_rel_err", 0.3}, {"bic", 4}}},
       {"time_s", 0.1},
       {"termination", "CONVERGENCE"}});
  auto r = run({"runs"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out,
            "RUN  STATE     SAMPLE  DONE  FAILED  CREATED  FINISHED\n"
            "3    finished  w       5/5   0       c        f\n");
  r = run({"show", "3", "--targets"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("run 3 (u): finished\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0      done   1         0    0    10   180  c0"), std::string::npos)
      << r.out;
  EXPECT_EQ(daemon.requests_to("GET", "/api/v1/runs/3")[0].query,
            (std::map<std::string, std::string>{{"targets", "1"}}));
  r = run({"devices", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out), (json{{"devices", json::array()}}));
  r = run({"fit", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("model lambert\n  kd  0.9  ± 0.01\n", 0), 0u) << r.out;
  EXPECT_EQ(body_of("POST", "/api/v1/runs/3/fit"), (json{{"model", "auto"}}));
}

}  // namespace
