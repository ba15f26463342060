// gonioctl's commands of the daemon and the instrument: status, devices, pause, resume,
// abort, continue, estop, reset, home, move, capture, calibrate (commands.h).
#include <fmt/format.h>

#include <filesystem>

#include "commands.h"
#include "format.h"

namespace gonio::gonioctl {
namespace {

using nlohmann::json;

std::string state_of(const json& status) {
  const json& state = field(status, "state");
  return state.is_string() ? state.get<std::string>() : "";
}

// A run-control command's answer: the daemon's new status.
int control_done(Context& ctx, const api::ApiResult<json>& answer, std::string_view done) {
  if (!answer) return report(ctx, answer.error());
  if (ctx.json) {
    print_json(*answer);
    return kExitOk;
  }
  const std::string state = state_of(*answer);
  print_text(state.empty() ? fmt::format("{}\n", done)
                           : fmt::format("{}; goniod is {}\n", done, state));
  return kExitOk;
}

}  // namespace

int cmd_status(Context& ctx) {
  auto status = ctx.client.status();
  if (!status) return report(ctx, status.error());
  if (ctx.json) {
    print_json(*status);
  } else {
    auto url = ctx.client.url();
    print_text(status_text(*status, url ? *url : "?"));
  }
  return kExitOk;
}

int cmd_devices(Context& ctx) {
  auto devices = ctx.client.devices();
  if (!devices) return report(ctx, devices.error());
  if (ctx.json)
    print_json(*devices);
  else
    print_text(devices_text(*devices));
  return kExitOk;
}

int cmd_pause(Context& ctx, bool now) {
  return control_done(ctx, ctx.client.pause(now ? api::PauseMode::kNow : api::PauseMode::kBoundary),
                      now ? "paused at once (the interrupted target is measured again on resume)"
                          : "pause requested: the run pauses once the current target is "
                            "committed");
}

int cmd_resume(Context& ctx) {
  return control_done(ctx, ctx.client.resume(), "resumed");
}

int cmd_abort(Context& ctx, std::optional<std::int64_t> run) {
  if (run)
    return control_done(ctx, ctx.client.abort_run(*run), fmt::format("run {} aborted", *run));
  return control_done(ctx, ctx.client.abort(),
                      "aborted: axes stopped, shutter closed; what was committed stays");
}

int cmd_continue(Context& ctx, const std::string& request) {
  std::string id = request;
  if (id.empty()) {
    auto status = ctx.client.status();
    if (!status) return report(ctx, status.error());
    const json& waiting = field(*status, "waiting");
    if (!field(waiting, "id").is_string())
      return report(ctx, kExitRefused,
                    fmt::format("continue: nothing is waiting for the operator (goniod is {})",
                                state_of(*status).empty() ? "?" : state_of(*status)));
    id = field(waiting, "id").get<std::string>();
  }
  return control_done(ctx, ctx.client.continue_request(id),
                      fmt::format("request {} continued", id));
}

int cmd_estop(Context& ctx) {
  return control_done(ctx, ctx.client.estop(),
                      "emergency stop: every axis stopped, shutter closed (faulted until "
                      "`gonioctl reset`; no substitute for the hardware safety circuit)");
}

int cmd_reset(Context& ctx) {
  return control_done(ctx, ctx.client.reset(), "reset");
}
int cmd_home(Context& ctx) {
  return control_done(ctx, ctx.client.home(), "homing started");
}

namespace {
int moved(Context& ctx, const api::ApiResult<json>& answer) {
  if (!answer) return report(ctx, answer.error());
  if (ctx.json) {
    print_json(*answer);
  } else {
    const json& joints = field(*answer, "joints");
    print_text(fmt::format("at joints: {}\n", joints_text(joints)));
  }
  return kExitOk;
}
}  // namespace

int cmd_move(Context& ctx, const kinematics::DirectionPair& pair) {
  return moved(ctx, ctx.client.move(pair));
}
int cmd_move(Context& ctx, const kinematics::Joints& joints) {
  return moved(ctx, ctx.client.move(joints));
}

int cmd_capture(Context& ctx, const api::CaptureRequest& request, const std::string& output) {
  if (output.empty()) {
    auto figures = ctx.client.capture(request);
    if (!figures) return report(ctx, figures.error());
    if (ctx.json)
      print_json(*figures);
    else
      print_text(capture_text(*figures));
    return kExitOk;
  }
  auto png = ctx.client.capture_png(request);
  if (!png) return report(ctx, png.error());
  if (auto written = write_output(output, *png); !written)
    return report(ctx, kExitRefused, written.error().message);
  if (ctx.json)
    print_json({{"file", output}, {"bytes", png->size()}, {"format", "png"}});
  else
    print_text(fmt::format("wrote {} ({} bytes, 16-bit PNG)\n", output, png->size()));
  return kExitOk;
}

int cmd_calibrate(Context& ctx, const CalibrateArgs& args) {
  nlohmann::json white = nlohmann::json::object();
  if (args.reflectance) white["reflectance_factor"] = *args.reflectance;
  if (args.reflectance_sigma) white["reflectance_factor_sigma"] = *args.reflectance_sigma;
  if (args.table_sigma) white["table_relative_sigma"] = *args.table_sigma;
  if (!args.serial.empty()) white["serial"] = args.serial;
  if (!args.certificate_date.empty()) white["certificate_date"] = args.certificate_date;
  if (!white.empty() && !args.reflectance && args.table_path.empty())
    return report(ctx, kExitUsage,
                  "calibrate: the certificate options need --reflectance or --certified-table "
                  "(a certificate given here replaces the daemon's configured one as a whole)");
  if (!args.table_path.empty()) {
    auto text = read_text(args.table_path);
    if (!text) return report(ctx, kExitRefused, "--certified-table: " + text.error().message);
    white["table"] = std::move(*text);
    white["table_name"] = std::filesystem::path(args.table_path).filename().string();
  }
  return control_done(
      ctx, ctx.client.calibrate(args.instrument_name, white.empty() ? nlohmann::json() : white),
      "calibration started: `gonioctl status` shows what it asks for, "
      "`gonioctl continue` answers each mount request");
}

}  // namespace gonio::gonioctl
