// gonioctl's human output (cli/gonioctl/format.h): durations, the progress bar and its line
// for `watch`, the status text; and that odd JSON never throws.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "format.h"

namespace {

using namespace gonio::gonioctl;
using nlohmann::json;

const json kRunning = json::parse(R"({
  "state": "running", "since": "2026-12-13T15:01:02.345Z", "homed": true,
  "calibration": "9f86d081884c7d659a2feaa0c55ad015",
  "run": {"id": 3, "uuid": "u", "sample": "glossy-1", "targets": 120, "done": 37, "failed": 0,
          "current": {"target": 37, "stage": "expose", "theta_i": 30, "phi_i": 0,
                      "theta_o": 40, "phi_o": 180,
                      "joints": {"light": 30, "detector": -40, "tilt": 0, "azimuth": 0}},
          "elapsed_s": 512.3, "eta_s": 1210.0},
  "queue": [{"run": 4, "uuid": "v", "sample": "white-tile", "targets": 50,
             "submitted": "2026-12-13T15:00:00.000Z"}],
  "waiting": null, "suspended": null, "fault": null})");

TEST(GonioctlFormat, Durations) {
  EXPECT_EQ(format_duration(0), "0s");
  EXPECT_EQ(format_duration(59.4), "59s");
  EXPECT_EQ(format_duration(59.6), "1m00s");
  EXPECT_EQ(format_duration(1210), "20m10s");
  EXPECT_EQ(format_duration(3599.6), "1h00m");
  EXPECT_EQ(format_duration(3725), "1h02m");
  EXPECT_EQ(format_duration(86399), "23h59m");
  EXPECT_EQ(format_duration(90061), "1d01h");
  EXPECT_EQ(format_duration(-1), "--");
  EXPECT_EQ(format_duration(std::nan("")), "--");
  EXPECT_EQ(format_duration(INFINITY), "--");
}

TEST(GonioctlFormat, ProgressBar) {
  EXPECT_EQ(progress_bar(0, 5), "[     ]");
  EXPECT_EQ(progress_bar(1, 5), "[=====]");
  EXPECT_EQ(progress_bar(0.31, 20), "[======>             ]");  // 6.2 cells
  EXPECT_EQ(progress_bar(0.5, 10), "[=====     ]");             // exactly 5: no partial cell
  EXPECT_EQ(progress_bar(0.01, 10), "[>         ]");
  EXPECT_EQ(progress_bar(1.7, 4), "[====]");  // clamped
  EXPECT_EQ(progress_bar(-3, 4), "[    ]");
  EXPECT_EQ(progress_bar(std::nan(""), 4), "[    ]");
}

TEST(GonioctlFormat, WidthsCountCodePoints) {
  EXPECT_EQ(display_width("θi 30 φi 0"), 10u);
  EXPECT_EQ(fit_width("θi 30 φi 0", 4), "θi 3");
  EXPECT_EQ(fit_width("θφθ", 2), "θφ");
  EXPECT_EQ(fit_width("short", 80), "short");
}

TEST(GonioctlFormat, TheLineRedrawnOnATerminal) {
  const Progress p = progress_of(kRunning);
  EXPECT_EQ(p.run, 3);
  EXPECT_EQ(p.done, 37);
  EXPECT_EQ(p.targets, 120);
  EXPECT_EQ(p.stage, "expose");
  EXPECT_EQ(progress_bar_line(p, 200),
            "run 3 [======>             ] 37/120 30% ETA 20m10s  θi 30 φi 0 θo 40 φo 180 expose");
  // Cut to the terminal's width, at a code point.
  const std::string cut = progress_bar_line(p, 60);
  EXPECT_EQ(display_width(cut), 60u);
  EXPECT_EQ(cut, "run 3 [======>             ] 37/120 30% ETA 20m10s  θi 30 φi");

  json paused = kRunning;
  paused["state"] = "paused";
  paused["run"]["failed"] = 2;
  paused["suspended"] = {{"reason", "lamp off"}, {"since", "…"}, {"auto_resume", true}};
  EXPECT_EQ(progress_bar_line(progress_of(paused), 200),
            "run 3 [======>             ] 39/120 32% ETA 20m10s (2 failed)  θi 30 φi 0 θo 40 φo "
            "180 expose paused — suspended: lamp off");
}

TEST(GonioctlFormat, TheLineForALog) {
  EXPECT_EQ(progress_log_line(progress_of(kRunning)),
            "run 3: 37/120 done, 0 failed (30%), ETA 20m10s, target 37 θ_i 30 φ_i 0 θ_o 40 φ_o "
            "180 expose, running");
  json idle = {{"state", "idle"}, {"run", nullptr}};
  EXPECT_EQ(progress_log_line(progress_of(idle)), "goniod idle: no run");
}

TEST(GonioctlFormat, StatusText) {
  EXPECT_EQ(status_text(kRunning, "http://127.0.0.1:8470"),
            "goniod at http://127.0.0.1:8470: running since 2026-12-13T15:01:02.345Z, homed, "
            "calibration 9f86d081884c\n"
            "run 3 (glossy-1): 37/120 targets done, 0 failed, elapsed 8m32s, ETA 20m10s\n"
            "  target 37: θ_i 30 φ_i 0 θ_o 40 φ_o 180, stage expose (joints light 30 detector "
            "-40 tilt 0 azimuth 0)\n"
            "queued: run 4 (white-tile, 50 targets, submitted 2026-12-13T15:00:00.000Z)\n");
  json waiting = {{"state", "paused"},
                  {"since", "t0"},
                  {"homed", false},
                  {"calibration", nullptr},
                  {"run", nullptr},
                  {"waiting",
                   {{"id", "op-7"},
                    {"what", "mount:white_standard"},
                    {"message", "mount the white reference"},
                    {"since", "t1"}}},
                  {"fault", "estop"}};
  EXPECT_EQ(status_text(waiting, "U"),
            "goniod at U: paused since t0, not homed, no calibration\n"
            "no run\n"
            "waiting for the operator since t1 (op-7, mount:white_standard): mount the white "
            "reference\n"
            "fault: estop (`gonioctl reset` once the instrument was checked)\n");
}

TEST(GonioctlFormat, RunsAndDevicesAreAlignedTables) {
  const json runs = json::parse(R"({"runs": [
    {"id": 12, "state": "running", "sample": "glossy-1", "targets": 120, "done": 37, "failed": 0,
     "created": "c12", "started": "s", "finished": ""},
    {"id": 3, "state": "finished", "sample": "w", "targets": 5, "done": 5, "failed": 1,
     "created": "c3", "started": "s", "finished": "f3"}]})");
  EXPECT_EQ(runs_text(runs),
            "RUN  STATE     SAMPLE    DONE    FAILED  CREATED  FINISHED\n"
            "12   running   glossy-1  37/120  0       c12\n"
            "3    finished  w         5/5     1       c3       f3\n");
  EXPECT_EQ(runs_text(json{{"runs", json::array()}}), "no runs\n");
  const json devices = json::parse(R"({"devices": [
    {"name": "light", "kind": "axis", "vendor": "sim", "model": "m", "serial": "1",
     "firmware": "2", "position_deg": 30.5, "homed": true, "state": "ok"},
    {"name": "camera", "kind": "camera", "vendor": "sim", "model": "cam", "serial": "9",
     "firmware": "1.0", "state": "ok"}]})");
  EXPECT_EQ(devices_text(devices),
            "NAME    KIND    VENDOR  MODEL  SERIAL  FIRMWARE  POSITION  HOMED  STATE\n"
            "light   axis    sim     m      1       2         30.5°     yes    ok\n"
            "camera  camera  sim     cam    9       1.0       -         -      ok\n");
}

TEST(GonioctlFormat, SubmitAndFitTexts) {
  EXPECT_EQ(submit_text({{"run", 3},
                         {"uuid", "u"},
                         {"targets", 120},
                         {"unreachable", 4},
                         {"unreachable_report", "target 7: in the retro-reflection gap"},
                         {"estimate_s", 1800.4},
                         {"queue_position", 0}}),
            "run 3 submitted: 120 targets, 4 unreachable, estimated 30m00s\n"
            "it starts now\n"
            "target 7: in the retro-reflection gap\n");
  EXPECT_EQ(submit_text({{"run", 4},
                         {"targets", 1},
                         {"unreachable", 0},
                         {"estimate_s", 5},
                         {"queue_position", 2}}),
            "run 4 submitted: 1 targets, 0 unreachable, estimated 5s\nqueued at position 2\n");
  const json fit = json::parse(R"({"model": "lambert+ggx", "params": {"kd": 0.5, "alpha": 0.125},
    "stderr": {"kd": 0.001, "alpha": null},
    "metrics": {"n": 100, "rmse": 0.01, "log_rmse": 0.02, "max_rel_err": 0.1, "bic": -300},
    "time_s": 0.5, "termination": "CONVERGENCE"})");
  EXPECT_EQ(fit_text(fit),
            "model lambert+ggx\n"
            "  alpha  0.125\n"  // the keys as the JSON object orders them
            "  kd     0.5    ± 0.001\n"
            "n 100, rmse 0.01, log_rmse 0.02, max_rel_err 0.1, bic -300\n"
            "time 0.5 s\n"
            "termination CONVERGENCE\n");
  // With the samples' systematic σ: the total, then both parts.
  const json with_sys = json::parse(R"({"model": "lambert", "params": {"lambert.rho": 0.05},
    "stderr": {"lambert.rho": 4e-05}, "stderr_systematic": {"lambert.rho": 0.0001},
    "stderr_total": {"lambert.rho": 0.000108}})");
  EXPECT_EQ(fit_text(with_sys),
            "model lambert\n"
            "  lambert.rho  0.05  ± 0.00011 (statistical 4e-05, systematic 0.0001)\n");
}

TEST(GonioctlFormat, OddJsonNeverThrows) {
  const json odd[] = {json(),
                      json::array(),
                      json("x"),
                      json{{"run", "3"}, {"state", 1}},
                      json{{"run", {{"current", 5}, {"targets", "many"}}}},
                      json{{"runs", {1, 2}}, {"devices", "none"}, {"queue", {{"a", 1}}}}};
  for (const json& j : odd) {
    EXPECT_NO_THROW(progress_bar_line(progress_of(j), 80)) << j.dump();
    EXPECT_NO_THROW(progress_log_line(progress_of(j))) << j.dump();
    EXPECT_NO_THROW(status_text(j, "U")) << j.dump();
    EXPECT_NO_THROW(runs_text(j)) << j.dump();
    EXPECT_NO_THROW(devices_text(j)) << j.dump();
    EXPECT_NO_THROW(run_text(j)) << j.dump();
    EXPECT_NO_THROW(submit_text(j)) << j.dump();
    EXPECT_NO_THROW(fit_text(j)) << j.dump();
    EXPECT_NO_THROW(capture_text(j)) << j.dump();
  }
}

}  // namespace
