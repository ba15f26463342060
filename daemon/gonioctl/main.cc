// gonioctl: the command-line client of goniod (docs/reference.md §6.1), for people at a terminal
// and for sweep scripts. docs/gonioctl.md is the reference of every command, its options,
// its output and its exit codes (the same for every command: 0 success; 1 the daemon
// refused the request; 2 a malformed command line; 3 a waited-for run was aborted; 4 the
// instrument faulted; 5 the daemon cannot be reached).
//
//   gonioctl check PLAN.toml [--config INSTRUMENT.toml] [--json]    (no daemon needed)
//   gonioctl submit PLAN.toml [--wait] [--allow-uncalibrated]
//   gonioctl status | watch [RUN] | runs | show RUN [--targets] | devices
//   gonioctl pause [--now] | resume | abort [RUN] | continue [REQUEST] | estop | reset
//   gonioctl home | move θi φi θo φo | move --joints L D T A | calibrate
//   gonioctl capture [--exposure-us N] [--dark] [-o FRAME.png]
//   gonioctl export RUN --format csv|fit|merl [--model NAME] [-o FILE] | fit RUN [--model M]
//
// Where the daemon is: --url (http://, or https:// through a TLS proxy, --ca-cert for its
// CA), --token-file, else --state-dir DIR (env GONIOD_STATE_DIR, default /var/lib/goniod)
// with DIR/endpoint, DIR/token and DIR/read-token (api/client.h).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "check.h"
#include "commands.h"
#include "context.h"
#include "gonio/api/client.h"

namespace {

using namespace gonio::gonioctl;
namespace api = gonio::api;

std::chrono::milliseconds to_ms(double seconds) {
  return std::chrono::milliseconds(static_cast<std::int64_t>(std::llround(seconds * 1000.0)));
}

// Everything the command line can say: the options, and each subcommand to ask whether it
// was the one given.
struct CommandLine {
  api::ClientOptions client;
  bool json = false;
  double timeout_s = 0, retry_for_s = 120;

  CLI::App* check = nullptr;
  std::string plan_path, config_path;
  bool check_json = false;

  CLI::App* submit = nullptr;
  SubmitArgs submit_args;
  CLI::App* status = nullptr;
  CLI::App* watch = nullptr;
  CLI::Option* watch_run_opt = nullptr;
  std::int64_t watch_run = 0;
  CLI::App* runs = nullptr;
  CLI::App* show = nullptr;
  std::int64_t show_run = 0;
  bool show_targets = false;
  CLI::App* exp = nullptr;
  std::int64_t export_run = 0;
  std::string export_format, export_model, export_output;
  bool export_rejected = false;
  CLI::App* fit = nullptr;
  std::int64_t fit_run = 0;
  std::string fit_model = "auto", fit_loss;

  CLI::App* pause = nullptr;
  bool pause_now = false;
  CLI::App* resume = nullptr;
  CLI::App* abort = nullptr;
  CLI::Option* abort_run_opt = nullptr;
  std::int64_t abort_run = 0;
  CLI::App* cont = nullptr;
  std::string request_id;
  CLI::App* estop = nullptr;
  CLI::App* reset = nullptr;
  CLI::App* home = nullptr;
  CLI::App* move = nullptr;
  std::vector<double> angles, joints;
  CLI::App* capture = nullptr;
  CLI::Option* exposure_opt = nullptr;
  api::CaptureRequest capture_request;
  double exposure_us = 0;
  std::string capture_output;
  CLI::App* calibrate = nullptr;
  CalibrateArgs calibrate_args;
  CLI::Option *reflectance_opt = nullptr, *reflectance_sigma_opt = nullptr,
              *table_sigma_opt = nullptr;
  double reflectance = 0, reflectance_sigma = 0, table_sigma = 0;
  CLI::App* devices = nullptr;
};

void add_global_options(CLI::App& app, CommandLine& c) {
  app.add_option("--url", c.client.url,
                 "the daemon's address, http://HOST:PORT or https://HOST[:PORT] through a TLS "
                 "proxy (default: from the state dir's endpoint file)");
  app.add_option("--ca-cert", c.client.ca_cert_file,
                 "https: a CA certificate (PEM) to trust besides the system's, e.g. the lab's");
  app.add_option("--token-file", c.client.token_file,
                 "the token file (default: STATE_DIR/token for commands that change something, "
                 "STATE_DIR/read-token for those that only read)");
  app.add_option("--state-dir", c.client.state_dir,
                 "goniod's state dir (default $GONIOD_STATE_DIR, else /var/lib/goniod)");
  app.add_flag("--json", c.json, "print one JSON document on stdout instead of text");
  app.add_option("--timeout", c.timeout_s,
                 "seconds to wait for any answer (default 30, and 600 "
                 "for move, capture, fit and export)")
      ->check(CLI::PositiveNumber);
  app.add_option("--retry-for", c.retry_for_s,
                 "seconds a waiting command keeps trying to reach the daemon (default 120)")
      ->check(CLI::NonNegativeNumber);
  // check: unchanged, no daemon.
  c.check = app.add_subcommand("check", "validate a sweep plan without running it");
  c.check->add_option("plan", c.plan_path, "the plan file (TOML, docs/plan.md)")->required();
  c.check->add_option("--config", c.config_path,
                      "instrument configuration (default examples/ref4-sim.toml)");
  c.check->add_flag("--json", c.check_json, "print the result as JSON");
}

// The commands about runs: submit, status, watch, runs, show, export, fit.
void add_run_commands(CLI::App& app, CommandLine& c) {
  c.submit = app.add_subcommand("submit", "submit a sweep plan to the daemon's queue");
  c.submit->add_option("plan", c.submit_args.plan_path, "the plan file (TOML, docs/plan.md)")
      ->required();
  c.submit->add_flag(
      "--wait", c.submit_args.wait,
      "wait until the run ends: exit 0 finished, 3 aborted, 4 faulted, 5 unreachable");
  c.submit->add_flag("--allow-uncalibrated", c.submit_args.allow_uncalibrated,
                     "run without a calibration (relative units, flagged)");
  c.status = app.add_subcommand("status", "the daemon's state, run, queue and requests");
  c.watch = app.add_subcommand("watch", "follow a run's progress until it ends");
  c.watch_run_opt =
      c.watch
          ->add_option("run", c.watch_run,
                       "the run (default: the current one, else the next queued)")
          ->check(CLI::PositiveNumber);
  c.runs = app.add_subcommand("runs", "every run, newest first");
  c.show = app.add_subcommand("show", "one run, its plan and provenance");
  c.show->add_option("run", c.show_run, "the run")->required()->check(CLI::PositiveNumber);
  c.show->add_flag("--targets", c.show_targets, "with the state of every target");
  c.exp = app.add_subcommand("export", "a run's samples (csv), fit (fit) or MERL table (merl)");
  c.exp->add_option("run", c.export_run, "the run")->required()->check(CLI::PositiveNumber);
  c.exp->add_option("--format", c.export_format, "csv, fit or merl")
      ->required()
      ->check(CLI::IsMember({"csv", "fit", "merl"}));
  c.exp->add_option("--model", c.export_model, "fit, merl: a model name or auto (default auto)");
  c.exp->add_flag("--rejected", c.export_rejected, "csv: with the rejected samples");
  c.exp->add_option("-o,--output", c.export_output, "the file (default stdout; merl needs one)");
  c.fit = app.add_subcommand("fit", "fit a BRDF model to a run's samples");
  c.fit->add_option("run", c.fit_run, "the run")->required()->check(CLI::PositiveNumber);
  c.fit->add_option("--model", c.fit_model, "a model name (docs/fitting.md) or auto")
      ->capture_default_str();
  c.fit->add_option("--loss", c.fit_loss, "the loss (docs/fitting.md; default the fitter's)");
}

// The commands to the instrument: pause, resume, abort, continue, estop, reset, home, move,
// capture, calibrate, devices.
void add_control_commands(CLI::App& app, CommandLine& c) {
  c.pause = app.add_subcommand("pause", "pause the run after the current target");
  c.pause->add_flag("--now", c.pause_now, "pause at once (the interrupted target is redone)");
  c.resume = app.add_subcommand("resume", "resume a paused run");
  c.abort = app.add_subcommand("abort", "abort the current run, or RUN (current or queued)");
  c.abort_run_opt =
      c.abort->add_option("run", c.abort_run, "the run")->check(CLI::PositiveNumber);
  c.cont = app.add_subcommand("continue", "the operator did what the waiting request asked");
  c.cont->add_option("request", c.request_id, "the request id (default: the one waiting)");
  c.estop = app.add_subcommand("estop", "emergency stop: every axis, the shutter");
  c.reset = app.add_subcommand("reset", "leave the faulted state after a check");
  c.home = app.add_subcommand("home", "home every axis");
  c.move = app.add_subcommand("move", "move to a direction pair (degrees) or to joints");
  c.move->add_option("angles", c.angles, "THETA_I PHI_I THETA_O PHI_O, degrees")->expected(0, 4);
  c.move->add_option("--joints", c.joints, "LIGHT DETECTOR TILT AZIMUTH, degrees")->expected(4);
  c.capture = app.add_subcommand("capture", "one frame at the current pose");
  c.exposure_opt = c.capture->add_option("--exposure-us", c.exposure_us, "exposure time, µs")
                       ->check(CLI::PositiveNumber);
  c.capture->add_flag("--dark", c.capture_request.dark, "with the shutter closed");
  c.capture->add_option("-o,--output", c.capture_output, "write the frame as a 16-bit PNG");
  c.calibrate = app.add_subcommand("calibrate", "run the instrument calibration");
  c.calibrate->add_option("--instrument-name", c.calibrate_args.instrument_name,
                          "the name it is stored under");
  // The white standard's certificate, instead of [daemon.calibration.white_standard].
  c.reflectance_opt =
      c.calibrate->add_option("--reflectance", c.reflectance, "the standard's certified R(0°/45°)");
  c.reflectance_sigma_opt = c.calibrate->add_option("--reflectance-sigma", c.reflectance_sigma,
                                                    "its standard uncertainty (k = 1)");
  c.calibrate->add_option("--certified-table", c.calibrate_args.table_path,
                          "the standard's certified BRDF table (a sample file), instead of R");
  c.table_sigma_opt = c.calibrate->add_option("--table-sigma", c.table_sigma,
                                              "the table's relative standard uncertainty (k = 1)");
  c.calibrate->add_option("--standard-serial", c.calibrate_args.serial,
                          "the standard's serial number");
  c.calibrate->add_option("--certificate-date", c.calibrate_args.certificate_date,
                          "the certificate's date, YYYY-MM-DD");
  c.devices = app.add_subcommand("devices", "the axes, the light source, the camera");
}

int run_export(Context& ctx, const CommandLine& c) {
  api::ExportRequest request;
  request.format = c.export_format == "csv"   ? api::ExportFormat::kCsv
                   : c.export_format == "fit" ? api::ExportFormat::kFit
                                              : api::ExportFormat::kMerl;
  request.rejected = c.export_rejected;
  if (request.format != api::ExportFormat::kCsv)
    request.model = c.export_model.empty() ? "auto" : c.export_model;
  else if (!c.export_model.empty())
    return report(ctx, kExitUsage, "export --format csv: --model is for fit and merl");
  if (request.format == api::ExportFormat::kMerl && c.export_output.empty())
    return report(ctx, kExitUsage,
                  "export --format merl writes a binary table: give -o FILE (or -o - for "
                  "stdout)");
  return cmd_export(ctx, c.export_run, request, c.export_output);
}

int run_move(Context& ctx, const CommandLine& c) {
  if (c.joints.size() == 4 && c.angles.empty())
    return cmd_move(ctx,
                    gonio::kinematics::Joints{c.joints[0], c.joints[1], c.joints[2], c.joints[3]});
  if (c.angles.size() == 4 && c.joints.empty())
    return cmd_move(ctx, gonio::kinematics::DirectionPair{{c.angles[0], c.angles[1]},
                                                          {c.angles[2], c.angles[3]}});
  return report(ctx, kExitUsage,
                "move: give THETA_I PHI_I THETA_O PHI_O, or --joints LIGHT DETECTOR TILT "
                "AZIMUTH (degrees)");
}

// The command given, or nullopt when it is none of the run commands.
std::optional<int> dispatch_run_command(Context& ctx, CommandLine& c) {
  if (c.submit->parsed()) return cmd_submit(ctx, c.submit_args);
  if (c.status->parsed()) return cmd_status(ctx);
  if (c.watch->parsed())
    return cmd_watch(ctx,
                     c.watch_run_opt->count() > 0 ? std::optional(c.watch_run) : std::nullopt);
  if (c.runs->parsed()) return cmd_runs(ctx);
  if (c.show->parsed()) return cmd_show(ctx, c.show_run, c.show_targets);
  if (c.exp->parsed()) return run_export(ctx, c);
  if (c.fit->parsed()) return cmd_fit(ctx, c.fit_run, c.fit_model, c.fit_loss);
  return std::nullopt;
}

int dispatch_control_command(Context& ctx, CommandLine& c) {
  if (c.pause->parsed()) return cmd_pause(ctx, c.pause_now);
  if (c.resume->parsed()) return cmd_resume(ctx);
  if (c.abort->parsed())
    return cmd_abort(ctx,
                     c.abort_run_opt->count() > 0 ? std::optional(c.abort_run) : std::nullopt);
  if (c.cont->parsed()) return cmd_continue(ctx, c.request_id);
  if (c.estop->parsed()) return cmd_estop(ctx);
  if (c.reset->parsed()) return cmd_reset(ctx);
  if (c.home->parsed()) return cmd_home(ctx);
  if (c.move->parsed()) return run_move(ctx, c);
  if (c.capture->parsed()) {
    if (c.exposure_opt->count() > 0) c.capture_request.exposure_us = c.exposure_us;
    return cmd_capture(ctx, c.capture_request, c.capture_output);
  }
  if (c.calibrate->parsed()) {
    CalibrateArgs args = c.calibrate_args;
    if (c.reflectance_opt->count() > 0) args.reflectance = c.reflectance;
    if (c.reflectance_sigma_opt->count() > 0) args.reflectance_sigma = c.reflectance_sigma;
    if (c.table_sigma_opt->count() > 0) args.table_sigma = c.table_sigma;
    return cmd_calibrate(ctx, args);
  }
  if (c.devices->parsed()) return cmd_devices(ctx);
  return kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gonioctl: the command-line client of goniod (docs/gonioctl.md)"};
  app.require_subcommand(1);
  app.fallthrough();
  CommandLine c;
  add_global_options(app, c);
  add_run_commands(app, c);
  add_control_commands(app, c);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }

  if (c.check->parsed()) return run_check(c.plan_path, c.config_path, c.json || c.check_json);

  if (c.timeout_s > 0) c.client.read_timeout = c.client.long_read_timeout = to_ms(c.timeout_s);
  Context ctx{api::Client(c.client), c.json, ::isatty(STDOUT_FILENO) != 0, to_ms(c.retry_for_s)};
  if (!c.client.url.empty()) {
    if (auto url = api::parse_base_url(c.client.url, "--url"); !url)
      return report(ctx, kExitUsage, url.error().message);
  }
  if (auto code = dispatch_run_command(ctx, c)) return *code;
  return dispatch_control_command(ctx, c);
}
