// The routes over the store, read through a read-only store::Store of their own: runs,
// one run, its export (a sample file, a fit result, a MERL table) and its fit
// (docs/api.md, "Runs"). The fit JSON is brdf/fit_result.h's, the one gonio-fit writes.
#include <fmt/format.h>
#include <stdlib.h>
#include <unistd.h>

#include <charconv>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "gonio/brdf/factory.h"
#include "gonio/brdf/fit_result.h"
#include "gonio/brdf/fitter.h"
#include "gonio/brdf/material_export.h"
#include "gonio/brdf/model_selection.h"
#include "gonio/brdf/sample_file.h"
#include "server_impl.h"

namespace gonio::api {
namespace {

namespace fs = std::filesystem;

bool is_uuid(std::string_view s) {
  if (s.size() != 36) return false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (i == 8 || i == 13 || i == 18 || i == 23) {
      if (c != '-') return false;
    } else if (!std::isxdigit(static_cast<unsigned char>(c))) {
      return false;
    }
  }
  return true;
}

// A fit of a run's samples: its result JSON and the fitted model, for an export.
struct RunFit {
  nlohmann::ordered_json result;
  std::string model;
  std::vector<double> params;
};

Result<RunFit> fit_samples(const brdf::SampleSet& samples, const std::string& model_name,
                           const std::string& loss, int threads) {
  auto data = brdf::make_fit_data(samples);
  if (!data) return tl::unexpected(std::move(data.error()));
  brdf::FitOptions options;
  auto l = brdf::parse_fit_loss(loss);
  if (!l) return tl::unexpected(std::move(l.error()));
  options.loss = *l;
  options.threads = threads;
  GONIO_TRY(options.validate());
  if (model_name == "auto") {
    brdf::SelectionOptions so;
    so.fit = options;
    auto sel = brdf::select_model(*data, so);
    if (!sel) return tl::unexpected(std::move(sel.error()));
    return RunFit{brdf::fit_result_json(*sel, &*data), sel->fit.model, sel->fit.params};
  }
  auto model = brdf::make_model(model_name);
  if (!model) return tl::unexpected(std::move(model.error()));
  auto s = brdf::fit(*model, *data, options);
  if (!s) return tl::unexpected(std::move(s.error()));
  return RunFit{brdf::fit_result_json(*s), s->model, s->params};
}

// The MERL table's bytes: brdf::export_merl writes a file, so it goes through a private
// temporary folder.
Result<std::string> merl_bytes(const std::string& model_name, const std::vector<double>& params) {
  auto model = brdf::make_model(model_name);
  if (!model) return tl::unexpected(std::move(model.error()));
  std::error_code ec;
  std::string dir = (fs::temp_directory_path(ec) / "goniod-merl-XXXXXX").string();
  if (::mkdtemp(dir.data()) == nullptr)
    return make_error(ErrorCode::kIo, "export merl: cannot make a temporary folder {}", dir);
  const std::string path = dir + "/table.binary";
  auto written = brdf::export_merl(*model, params, path);
  std::string bytes;
  if (written) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    bytes = s.str();
  }
  fs::remove_all(dir, ec);
  if (!written) return tl::unexpected(std::move(written.error()));
  return bytes;
}

}  // namespace

std::optional<store::Store> ApiServer::Impl::open_store(Call& call) {
  std::error_code ec;
  if (options.store_path.empty() || !fs::exists(options.store_path, ec)) {
    send_error(call.res, 404, "not_found",
               fmt::format("no runs yet: the store {} does not exist",
                           options.store_path.empty() ? "(none configured)" : options.store_path));
    return std::nullopt;
  }
  store::StoreOptions so;
  so.read_only = true;
  auto store = store::Store::open(options.store_path, so);
  if (!store) {
    send_error(call.res, store.error());
    return std::nullopt;
  }
  return std::move(*store);
}

std::optional<store::RunInfo> ApiServer::Impl::find_run(Call& call, store::Store& store) {
  const std::string& text = call.params.at(0);
  std::int64_t id = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  const bool numeric = ec == std::errc() && end == text.data() + text.size();
  if (!(numeric && id > 0) && !is_uuid(text)) {
    send_error(call.res, 400, "invalid_argument",
               fmt::format("path: run {}: must be a run id (a positive integer) or a uuid",
                           describe_value(json(text), 60)));
    return std::nullopt;
  }
  auto run = numeric ? store.run(id) : store.run_by_uuid(text);
  if (!run) {
    // The store says kInvalidArgument for an id it does not have: that is a 404 here.
    if (run.error().code == ErrorCode::kInvalidArgument)
      send_error(call.res, 404, "not_found", fmt::format("no run {} in {}", text, store.path()));
    else
      send_error(call.res, run.error());
    return std::nullopt;
  }
  return std::move(*run);
}

void ApiServer::Impl::get_runs(Call& call) {
  std::error_code ec;
  if (options.store_path.empty() || !fs::exists(options.store_path, ec))
    return send_json(call.res, 200, json{{"runs", json::array()}});
  auto store = open_store(call);
  if (!store) return;
  auto runs = store->runs();
  if (!runs) return send_error(call.res, runs.error());
  std::sort(runs->begin(), runs->end(),
            [](const store::RunInfo& a, const store::RunInfo& b) { return a.id > b.id; });
  json list = json::array();
  for (const store::RunInfo& r : *runs)
    list.push_back(run_to_json(r));
  send_json(call.res, 200, json{{"runs", std::move(list)}});
}

void ApiServer::Impl::get_run(Call& call) {
  const std::string with = call.query_value("targets").value_or("0");
  if (with != "0" && with != "1")
    return send_error(
        call.res, 400, "invalid_argument",
        fmt::format("query.targets = {}: must be 0 or 1", describe_value(json(with))));
  auto store = open_store(call);
  if (!store) return;
  auto run = find_run(call, *store);
  if (!run) return;
  std::optional<std::vector<store::TargetInfo>> targets;
  if (with == "1") {
    auto t = store->targets(run->id);
    if (!t) return send_error(call.res, t.error());
    targets = std::move(*t);
  }
  send_json(call.res, 200, run_detail_to_json(*run, targets));
}

bool ApiServer::Impl::take_fit_turn(Call& call) {
  std::unique_lock lock(fit_mutex);
  if (fits_running >= options.max_fits && fits_waiting >= options.max_fits_waiting) {
    call.res.set_header("Retry-After", "10");
    send_error(call.res, 503, "unavailable",
               fmt::format("fits: {} running and {} waiting, the most this daemon takes; try "
                           "again later",
                           fits_running, fits_waiting));
    return false;
  }
  ++fits_waiting;
  fit_done.wait(lock, [this] { return fits_running < options.max_fits || stopping.load(); });
  --fits_waiting;
  if (stopping) {
    send_error(call.res, 503, "unavailable", "goniod is stopping");
    return false;
  }
  ++fits_running;
  return true;
}

void ApiServer::Impl::end_fit_turn() {
  {
    std::lock_guard lock(fit_mutex);
    --fits_running;
  }
  fit_done.notify_one();
}

void ApiServer::Impl::get_export(Call& call) {
  const auto format = call.query_value("format");
  if (!format)
    return send_error(call.res, 400, "invalid_argument",
                      "query.format: required (csv, fit or merl)");
  if (*format != "csv" && *format != "fit" && *format != "merl")
    return send_error(
        call.res, 400, "invalid_argument",
        fmt::format("query.format = {}: must be csv, fit or merl", describe_value(json(*format))));
  const std::string rejected = call.query_value("rejected").value_or("0");
  if (rejected != "0" && rejected != "1")
    return send_error(
        call.res, 400, "invalid_argument",
        fmt::format("query.rejected = {}: must be 0 or 1", describe_value(json(rejected))));
  const auto model = call.query_value("model");
  const auto loss = call.query_value("loss");
  if (*format == "csv" && (model || loss))
    return send_error(
        call.res, 400, "invalid_argument",
        fmt::format("query.{}: only for format=fit or merl", model ? "model" : "loss"));
  if (*format != "csv" && !model)
    return send_error(
        call.res, 400, "invalid_argument",
        fmt::format("query.model: required for format={} (a model name or auto)", *format));
  if (*format != "csv" && rejected == "1")
    return send_error(
        call.res, 400, "invalid_argument",
        "query.rejected = 1: only for format=csv (a fit leaves rejected samples out)");

  auto store = open_store(call);
  if (!store) return;
  auto run = find_run(call, *store);
  if (!run) return;
  store::SampleQuery q;
  q.include_rejected = rejected == "1";
  auto samples = store->samples(run->id, q);
  if (!samples) return send_error(call.res, samples.error());
  if (*format == "csv") {
    call.res.status = 200;
    call.res.set_content(brdf::format_samples(samples->set), "text/csv; charset=utf-8");
    return;
  }
  if (samples->set.samples.empty())
    return send_error(call.res, 409, "not_ready",
                      fmt::format("run {}: no samples to fit ({} of {} targets committed, {} "
                                  "samples left out for reject flags)",
                                  run->id, run->done, run->targets, samples->rejected));
  if (!take_fit_turn(call)) return;
  // The turn ends when the fit does, also when it throws.
  class Turn {
   public:
    explicit Turn(Impl& impl) : impl_(&impl) {}
    ~Turn() { end(); }
    Turn(const Turn&) = delete;
    Turn& operator=(const Turn&) = delete;
    void end() {
      if (impl_ != nullptr) impl_->end_fit_turn();
      impl_ = nullptr;
    }

   private:
    Impl* impl_;
  } turn(*this);
  auto fitted = fit_samples(samples->set, *model, loss.value_or("log"), options.fit_threads);
  turn.end();  // the next fit may start while this one's answer is written
  if (!fitted) return send_error(call.res, fitted.error());
  if (*format == "merl") {
    auto bytes = merl_bytes(fitted->model, fitted->params);
    if (!bytes) return send_error(call.res, bytes.error());
    call.res.status = 200;
    call.res.set_content(*bytes, "application/octet-stream");
    return;
  }
  fitted->result["store"] =
      brdf::store_source_json({store->path(), run->id, run->uuid, run->provenance.sample_id,
                               run->calibration_id, run->done, run->targets, samples->rejected});
  call.res.status = 200;
  call.res.set_content(
      fitted->result.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n",
      "application/json");
}

void ApiServer::Impl::post_fit(Call& call) {
  auto request = parse_fit_request(call.body);
  if (!request) return send_error(call.res, request.error());
  call.query = {{"format", "fit"}, {"model", request->model}, {"loss", request->loss}};
  get_export(call);
}

}  // namespace gonio::api
