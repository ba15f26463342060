// submit(): a plan validated, expanded and planned in the caller's thread (pure computation),
// then stored as a new run with its targets in the planned visiting order and queued
// (docs/daemon.md, "Submitting"). A bad plan is refused before anything is stored.
//
// A list plan's sample file comes with the request (the daemon may not see the client's
// folders): the plan and its files are written to <state_dir>/plans/<hash>/, the hash being
// SHA-256 of the plan's text and of each file's name and content (so that two submissions of
// one plan text with different files never share a folder), and the plan is parsed with its
// origin there; the store's events record the folder, so that a restarted engine parses the
// run's plan the same way.
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>

#include "engine_impl.h"
#include "gonio/common/sha256.h"
#include "gonio/plan/planner.h"
#include "gonio/plan/targets.h"
#include "gonio/store/records.h"
#include "store_rows.h"

namespace gonio::engine {
namespace {

namespace fs = std::filesystem;

// A file name the request may use: relative, inside its folder, nothing odd.
Result<void> check_name(const std::string& name, std::string_view what) {
  const fs::path p(name);
  if (name.empty() || p.is_absolute() || name.find('\0') != std::string::npos)
    return make_error(ErrorCode::kInvalidArgument,
                      "submit: {} = \"{}\": must be a relative file name", what, name);
  for (const fs::path& part : p.lexically_normal()) {
    if (part == ".." || part == ".")
      return make_error(ErrorCode::kInvalidArgument,
                        "submit: {} = \"{}\": must stay inside the plan's folder", what, name);
  }
  return {};
}

Result<void> write_text(const fs::path& path, const std::string& text) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) return make_error(ErrorCode::kIo, "submit: cannot write {}", path.string());
  return {};
}

// Messages about the daemon's copy name the file as the client knows it.
Error client_view(Error e, const std::string& folder) {
  if (folder.empty()) return e;
  const std::string prefix = folder + "/";
  for (std::size_t at; (at = e.message.find(prefix)) != std::string::npos;)
    e.message.erase(at, prefix.size());
  return e;
}

std::string pair_text(const kinematics::DirectionPair& p) {
  return fmt::format("θ_i {:g}° φ_i {:g}° θ_o {:g}° φ_o {:g}°", p.in.theta_deg, p.in.phi_deg,
                     p.out.theta_deg, p.out.phi_deg);
}

Result<void> check_request_names(const SubmitRequest& request) {
  GONIO_TRY(check_name(request.plan_name, "plan_name"));
  if (request.plan_name.find('/') != std::string::npos)
    return make_error(ErrorCode::kInvalidArgument,
                      "submit: plan_name = \"{}\": must be a file name without folders",
                      request.plan_name);
  for (const auto& [name, text] : request.files)
    GONIO_TRY(check_name(name, "files key"));
  return {};
}

// The folder of a list plan's files, <plans_dir>/<hash>/: SHA-256 of the plan's text and of
// each file's name and content. Written under a temporary name and renamed, so a folder is
// complete or absent; removed again at destruction when this submission wrote it and no
// stored run refers to it (keep()).
class PlanFolder {
 public:
  PlanFolder(PlanFolder&& o) noexcept
      : name_(std::move(o.name_)), path_(std::move(o.path_)), remove_(o.remove_) {
    o.remove_ = false;
  }
  PlanFolder& operator=(PlanFolder&&) = delete;
  PlanFolder(const PlanFolder&) = delete;
  PlanFolder& operator=(const PlanFolder&) = delete;
  ~PlanFolder() {
    std::error_code ec;
    if (remove_) fs::remove_all(path_, ec);
  }

  static Result<PlanFolder> stage(const fs::path& plans_dir, const SubmitRequest& request,
                                  const plan::Plan& plan) {
    GONIO_TRY(check_list_file(request, plan));
    PlanFolder f(hash_of(request), plans_dir);
    std::error_code ec;
    if (fs::exists(f.path_ / "plan.toml", ec)) return f;
    static std::atomic<unsigned> counter{0};
    const fs::path staging =
        plans_dir / fmt::format(".tmp-{}-{}-{}", f.name_.substr(0, 16), ::getpid(), counter++);
    fs::remove_all(staging, ec);
    GONIO_TRY(write_text(staging / "plan.toml", request.plan_text));
    for (const auto& [name, text] : request.files)
      GONIO_TRY(write_text(staging / fs::path(name).lexically_normal(), text));
    fs::rename(staging, f.path_, ec);
    if (ec)
      fs::remove_all(staging, ec);  // written by a submission of the same plan meanwhile
    else
      f.remove_ = true;
    return f;
  }

  const std::string& name() const { return name_; }  // empty: no folder (not a list plan)
  const fs::path& path() const { return path_; }
  void keep() { remove_ = false; }  // a stored run refers to it now

 private:
  PlanFolder(std::string name, const fs::path& plans_dir)
      : name_(std::move(name)), path_(plans_dir / name_) {}
  static Result<void> check_list_file(const SubmitRequest& request, const plan::Plan& plan) {
    const std::string used = fs::path(plan.list.file).lexically_normal().string();
    if (fs::path(plan.list.file).is_absolute())
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: targets.list.file = \"{}\": the daemon does not read the client's "
                        "folders; give a relative name and send the file with the plan",
                        request.plan_name, plan.list.file);
    if (request.files.contains(used)) return {};
    std::string sent;
    for (const auto& [name, text] : request.files)
      sent += (sent.empty() ? "" : ", ") + name;
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: targets.list.file = \"{}\": not among the files sent with the plan "
                      "({})",
                      request.plan_name, used, sent.empty() ? "none" : sent);
  }
  static std::string hash_of(const SubmitRequest& request) {
    Sha256 h;
    h.update(request.plan_text);
    for (const auto& [name, text] : request.files) {
      h.update(std::string_view("\0", 1));
      h.update(name);
      h.update(std::string_view("\0", 1));
      h.update(text);
    }
    std::string hex;
    for (const std::uint8_t b : h.finish())
      hex += fmt::format("{:02x}", b);
    return hex;
  }

  std::string name_;
  fs::path path_;
  bool remove_ = false;
};

// The plan's targets in their visiting order, and the result's counts and report.
struct PlannedRun {
  plan::TargetSet targets;
  plan::PlanSummary summary;
  SubmitResult result;
};

Result<PlannedRun> plan_run(const instrument::InstrumentConfig& instrument,
                            const plan::Plan& plan, const SubmitRequest& request,
                            const std::string& folder) {
  // An adaptive plan's targets are its pilot: stored as batch 0 (create_run), the rest chosen
  // from its samples during the run (adaptive_run.cc) and appended as batch 1.
  auto planner = plan::Planner::create(instrument, plan);
  if (!planner) return make_error(std::move(planner).error());
  auto targets = plan::make_targets(plan, &planner->geometry());
  if (!targets) return make_error(client_view(std::move(targets).error(), folder));
  auto summary = planner->plan(targets->targets);
  if (!summary) return make_error(std::move(summary).error());
  PlannedRun out{std::move(*targets), std::move(*summary), {}};
  SubmitResult& result = out.result;
  result.targets = static_cast<int>(out.summary.order.size());
  result.unreachable = static_cast<int>(out.summary.unreachable.size());
  result.estimate_s = out.summary.total_s;
  for (const plan::UnreachableTarget& u : out.summary.unreachable) {
    const plan::Target& t = out.targets.targets[u.target];
    result.unreachable_report +=
        fmt::format("{}target {}{} ({}): {}: {}", result.unreachable_report.empty() ? "" : "\n",
                    u.target, t.line > 0 ? fmt::format(" (line {})", t.line) : "",
                    pair_text(t.pair), kinematics::to_string(u.refusal.reason), u.refusal.message);
  }
  if (out.summary.order.empty())
    return make_error(ErrorCode::kInvalidArgument, "{}: none of its {} targets is reachable:\n{}",
                      request.plan_name, out.targets.targets.size(), result.unreachable_report);
  return out;
}

store::RunSpec run_spec(const SubmitRequest& request, const plan::Plan& plan,
                        const PlannedRun& planned, const std::string& calibration_id,
                        const std::vector<store::DeviceIdentity>& devices) {
  store::RunSpec spec;
  spec.plan = request.plan_text;
  spec.provenance.sample_id = plan.sample.id;
  spec.provenance.sample_description = plan.sample.description;
  spec.provenance.operator_name = plan.sample.operator_name;
  spec.provenance.x_axis_orientation =
      fmt::format("{} (x_axis_deg = {:g})", plan.sample.x_axis, plan.sample.x_axis_deg);
  spec.provenance.devices = devices;
  spec.calibration_id = calibration_id;
  for (const plan::PlannedMove& m : planned.summary.order)
    spec.targets.push_back(target_spec(planned.targets.targets[m.target].pair, m.joints));
  return spec;
}

}  // namespace

Result<void> RunEngine::Impl::accepting_runs() const {
  std::lock_guard lock(mutex);
  if (stopping) return make_error(ErrorCode::kNotReady, "submit: the daemon is stopping");
  if (status.state == EngineState::kFaulted)
    return make_error(ErrorCode::kNotReady, "submit: the engine is faulted ({}): reset it first",
                      status.fault);
  return {};
}

Result<SubmitResult> RunEngine::Impl::submit(const SubmitRequest& request) {
  GONIO_TRY(accepting_runs());
  GONIO_TRY(check_request_names(request));
  auto plan = plan::parse_plan_string(request.plan_text, request.plan_name);
  if (!plan) return make_error(std::move(plan).error());
  // A list plan: its files into the daemon's folder, and the plan parsed there.
  std::optional<PlanFolder> folder;
  if (plan->strategy == plan::Strategy::kList) {
    auto staged = PlanFolder::stage(plans_dir, request, *plan);
    if (!staged) return make_error(std::move(staged).error());
    folder.emplace(std::move(*staged));
    plan = plan::parse_plan_string(request.plan_text, (folder->path() / "plan.toml").string());
    if (!plan) return make_error(client_view(std::move(plan).error(), folder->path().string()));
  }
  const std::string folder_path = folder ? folder->path().string() : std::string();
  auto planned = plan_run(options.instrument, *plan, request, folder_path);
  if (!planned) return make_error(std::move(planned).error());

  // The calibration new runs use.
  std::optional<calibration::RunCalibration> cal;
  std::string cal_json, note;
  {
    std::lock_guard lock(mutex);
    cal = calibration;
    cal_json = calibration_json;
    note = calibration_note;
  }
  if (!cal && !request.allow_uncalibrated)
    return make_error(ErrorCode::kNotReady,
                      "submit: no calibration is loaded: {} (the request's allow_uncalibrated)",
                      note.empty() ? "none" : note);
  store::RunSpec spec =
      run_spec(request, *plan, *planned, cal ? cal->id : std::string(), identities);
  if (cal) spec.provenance.white_standard = cal->white_standard;
  SubmitResult result = std::move(planned->result);
  GONIO_TRY(store_and_queue(spec, cal ? &*cal : nullptr, cal_json,
                            folder ? folder->name() : std::string(), plan->sample.id, result));
  if (folder) folder->keep();
  log(spdlog::level::info,
      LogLine("run_submitted")
          .add("uuid", result.uuid)
          .add("plan", request.plan_name)
          .add("sample", plan->sample.id)
          .add("targets", result.targets)
          .add("unreachable", result.unreachable)
          .add("estimate_s", result.estimate_s)
          .add("calibration", cal ? cal->id : std::string("uncalibrated"))
          .add("queue_position", result.queue_position),
      result.run, std::nullopt);
  wake.notify_all();
  return result;
}

// The run stored (with its calibration and its plan folder's event) and queued; `result`
// gets its id, uuid and queue position.
Result<void> RunEngine::Impl::store_and_queue(const store::RunSpec& spec,
                                              const calibration::RunCalibration* cal,
                                              const std::string& cal_json,
                                              const std::string& folder_name,
                                              const std::string& sample_id,
                                              SubmitResult& result) {
  std::lock_guard store_lock(store_mutex);
  if (cal) GONIO_TRY(store->add_calibration(cal->id, cal_json));
  auto id = store->create_run(spec);
  if (!id) return make_error(std::move(id).error());
  result.run = *id;
  if (!folder_name.empty()) {
    if (auto ok = store->add_event(*id, std::nullopt, "plan_files", folder_name); !ok) {
      (void)store->set_run_state(*id, store::RunState::kAborted);
      return make_error(std::move(ok).error());
    }
  }
  auto info = store->run(*id);
  if (!info) return make_error(std::move(info).error());
  result.uuid = info->uuid;
  std::lock_guard lock(mutex);
  const bool starts_now =
      !status.run && status.queue.empty() &&
      (status.state == EngineState::kIdle || status.state == EngineState::kHoming);
  result.queue_position = starts_now ? 0 : static_cast<int>(status.queue.size()) + 1;
  status.queue.push_back({*id, info->uuid, sample_id, result.targets, info->created_utc});
  return {};
}

}  // namespace gonio::engine
