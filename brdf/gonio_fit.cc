// gonio-fit: fits a BRDF model to a sample file, offline (docs/reference.md §5.4).
//
//   gonio-fit SAMPLES.csv --model NAME|auto [-o RESULT.json] [--loss log|relative|cosine]
//   gonio-fit --store STORE.db --run ID|UUID --model NAME|auto [...the same options]
//             [--robust none|huber|cauchy] [--robust-scale D] [--epsilon E] [--starts N]
//             [--threads N] [--report brief|full] [--outliers FILE (with auto)]
//   gonio-fit --eval RESULT.json DIRECTIONS.csv
//   gonio-fit [SAMPLES.csv --model NAME | --from RESULT.json [SAMPLES.csv]]
//             [--export-merl OUT.binary] [--export-mitsuba OUT.xml] [--export-pbrt OUT.pbrt]
//             [--plot DIR]
//
// The result JSON holds model, params, stderr (null where the fit cannot give one, with the
// reason in stderr_note), for samples with sigma_sys also stderr_systematic and stderr_total
// (docs/fitting.md, "Total uncertainty"), metrics (n, rmse, log_rmse, max_rel_err, bic), time_s and
// the solver's termination; with --model auto also the candidates and the reasons for the choice
// (brdf/fit_result.h writes it, the same writer as goniod's export?format=fit). Without -o it is
// printed. The report goes to stderr. --eval prints the sample file with the brdf column filled by
// the model. Exit 0 on success; 1 with one line on stderr saying why otherwise (2 for a malformed
// command line).
//
// --store reads the samples of a run from goniod's store (store/store.h, read-only, so it
// may run beside the daemon; it sees the targets committed so far). Samples whose flags have
// a reject bit of the run's mask are left out, and stderr says how many; the result JSON
// names the store and the run under "store" instead of "samples".
//
// Exports (brdf/material_export.h) follow a fit, or --from reads an existing result instead
// of fitting: a MERL table (refused for an anisotropic fit), a Mitsuba 3 BSDF and pbrt-v4
// material lines where the renderer has the same BRDF (refused otherwise, with the reason;
// approximations are noted in the file and on stderr). --plot DIR writes DIR/slices.png and
// DIR/spheres.png (plot/fit_plots.h); with --from it needs the samples, from SAMPLES.csv or
// the result's "samples". A refused export exits 1 after the result JSON is written.
#include <fmt/format.h>
#include <glog/logging.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "gonio/brdf/factory.h"
#include "gonio/brdf/fit_data.h"
#include "gonio/brdf/fit_result.h"
#include "gonio/brdf/fitter.h"
#include "gonio/brdf/material_export.h"
#include "gonio/brdf/model_selection.h"
#include "gonio/brdf/sample_file.h"
#include "gonio/plot/fit_plots.h"
#include "gonio/store/store.h"

namespace {

using gonio::ErrorCode;
using gonio::Result;
using nlohmann::ordered_json;
namespace brdf = gonio::brdf;

Result<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return gonio::make_error(ErrorCode::kIo, "{}: cannot open", path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A result JSON read back: its model, parameters (checked) and the sample file it names.
struct LoadedResult {
  brdf::Model model;
  std::vector<double> params;
  std::string samples;  // "samples" of the result, empty when absent
};

Result<LoadedResult> read_result(const std::string& result_path) {
  auto text = read_text(result_path);
  if (!text) return gonio::make_error(text.error());
  ordered_json j = ordered_json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return gonio::make_error(ErrorCode::kInvalidArgument, "{}: not a JSON object", result_path);
  if (!j.contains("model") || !j["model"].is_string())
    return gonio::make_error(ErrorCode::kInvalidArgument, "{}: no \"model\" string", result_path);
  auto model = brdf::make_model(j["model"].get<std::string>());
  if (!model) return gonio::make_error(std::move(model.error()).with_context(result_path));
  if (!j.contains("params") || !j["params"].is_object())
    return gonio::make_error(ErrorCode::kInvalidArgument, "{}: no \"params\" object", result_path);
  std::vector<double> p(static_cast<std::size_t>(model->num_parameters()));
  for (int k = 0; k < model->num_parameters(); ++k) {
    const std::string& name = model->parameters()[static_cast<std::size_t>(k)].name;
    if (!j["params"].contains(name) || !j["params"][name].is_number())
      return gonio::make_error(ErrorCode::kInvalidArgument,
                               "{}: params.{}: missing or not a number (model {})", result_path,
                               name, model->name());
    p[static_cast<std::size_t>(k)] = j["params"][name].get<double>();
  }
  GONIO_TRY(model->check_parameters(p).map_error(
      [&](gonio::Error e) { return std::move(e).with_context(result_path); }));
  std::string samples;
  if (j.contains("samples") && j["samples"].is_string()) samples = j["samples"].get<std::string>();
  return LoadedResult{std::move(*model), std::move(p), std::move(samples)};
}

Result<void> evaluate(const std::string& result_path, const std::string& directions_path) {
  auto loaded = read_result(result_path);
  if (!loaded) return gonio::make_error(loaded.error());
  const brdf::Model& model = loaded->model;
  const std::vector<double>& p = loaded->params;
  brdf::SampleReadOptions ro;
  ro.require_brdf = false;
  auto set = brdf::read_sample_file(directions_path, ro);
  if (!set) return gonio::make_error(set.error());
  set->has_brdf = true;
  for (auto& s : set->samples)
    s.brdf = model.eval(p.data(), brdf::direction_from_angles_deg(s.theta_i_deg, s.phi_i_deg),
                        brdf::direction_from_angles_deg(s.theta_o_deg, s.phi_o_deg));
  std::fputs(brdf::format_samples(*set).c_str(), stdout);
  return {};
}

struct ExportRequest {
  std::string merl, mitsuba, pbrt, plot_dir;
  bool any() const {
    return !merl.empty() || !mitsuba.empty() || !pbrt.empty() || !plot_dir.empty();
  }
};

Result<void> write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) return gonio::make_error(ErrorCode::kIo, "{}: cannot write", path);
  return {};
}

// The exports and pictures asked for, of the model at params; `data` is needed for --plot.
// Notes on approximate mappings go to stderr, one line each.
Result<void> run_exports(const ExportRequest& req, const brdf::Model& model,
                         const std::vector<double>& params, const brdf::FitData* data) {
  if (!req.merl.empty()) {
    GONIO_TRY(brdf::export_merl(model, params, req.merl).map_error([&](gonio::Error e) {
      return std::move(e).with_context("--export-merl " + req.merl);
    }));
  }
  const auto material = [&](const std::string& path, const char* option,
                            Result<brdf::MaterialExport> (*make)(
                                const brdf::Model&, std::span<const double>, const std::string&),
                            const char* id) -> Result<void> {
    if (path.empty()) return {};
    auto e = make(model, params, id);
    if (!e)
      return gonio::make_error(std::move(e.error()).with_context(std::string(option) + " " + path));
    GONIO_TRY(write_text(path, e->text));
    for (const std::string& n : e->notes)
      std::fprintf(stderr, "gonio-fit: %s: %s\n", path.c_str(), n.c_str());
    return {};
  };
  GONIO_TRY(material(req.mitsuba, "--export-mitsuba", &brdf::export_mitsuba, "gonio_fit"));
  GONIO_TRY(material(req.pbrt, "--export-pbrt", &brdf::export_pbrt, "gonio_fit"));
  if (!req.plot_dir.empty()) {
    if (data == nullptr)
      return gonio::make_error(ErrorCode::kInvalidArgument,
                               "--plot {}: needs the samples (give SAMPLES.csv)", req.plot_dir);
    auto written = gonio::plot::write_fit_plots(model, params, *data, req.plot_dir);
    if (!written) return gonio::make_error(written.error());
  }
  return {};
}

// The samples of a run of a store, without the rejected ones; says on stderr what was read.
Result<brdf::SampleSet> read_store_samples(const std::string& path, const std::string& run_id,
                                           ordered_json& provenance) {
  gonio::store::StoreOptions options;
  options.read_only = true;
  auto store = gonio::store::Store::open(path, options);
  if (!store) return gonio::make_error(store.error());
  long long id = 0;
  const auto [end, ec] = std::from_chars(run_id.data(), run_id.data() + run_id.size(), id);
  const bool numeric = ec == std::errc() && end == run_id.data() + run_id.size();
  auto run = numeric ? store->run(id) : store->run_by_uuid(run_id);
  if (!run) return gonio::make_error(run.error());
  auto samples = store->samples(run->id);
  if (!samples) return gonio::make_error(samples.error());
  std::fprintf(stderr,
               "gonio-fit: %s run %lld (%s, sample %s, %s): %d of %d targets committed; %zu "
               "samples, %zu left out for reject flags (mask 0x%04x)\n",
               path.c_str(), static_cast<long long>(run->id), run->uuid.c_str(),
               run->provenance.sample_id.c_str(),
               std::string(gonio::store::to_string(run->state)).c_str(), run->done, run->targets,
               samples->set.size(), samples->rejected, static_cast<unsigned>(run->reject_mask));
  // An uncalibrated run has no absolute scale: its samples, and the fitted scales, are in
  // relative units (calibration/pipeline.h, kPatchRelative).
  const bool relative = run->calibration_id.empty();
  if (relative) {
    std::fprintf(stderr,
                 "gonio-fit: run %lld is uncalibrated: its BRDF values, and so the fitted "
                 "scales (albedos, specular scales), are in relative units, not sr⁻¹\n",
                 static_cast<long long>(run->id));
  }
  provenance =
      brdf::store_source_json({path, run->id, run->uuid, run->provenance.sample_id,
                               run->calibration_id, run->done, run->targets, samples->rejected});
  return std::move(samples->set);
}

// The command line.
struct Cli {
  std::string samples_path, model_name, output, eval_result, report = "brief";
  std::string loss = "log", robust;  // robust "": none, or detected by auto
  brdf::FitOptions options;
  ExportRequest req;
  std::string from;
  std::string store_path, store_run;
  std::string outliers;  // --outliers FILE
};

void add_options(CLI::App& app, Cli& cli) {
  app.add_option("samples", cli.samples_path, "sample file (CSV, docs/reference.md §5.1)");
  app.add_option(
      "--model", cli.model_name,
      "model: components joined by '+' (lambert+ggx) or auto; known components: " + [] {
        std::string s;
        for (const auto& n : brdf::component_names())
          s += (s.empty() ? "" : ", ") + n;
        return s;
      }());
  app.add_option("-o,--output", cli.output, "write the result JSON here (default: print it)");
  app.add_option("--eval", cli.eval_result,
                 "evaluate this result JSON at the directions of SAMPLES");
  app.add_option("--loss", cli.loss, "log, relative or cosine")->capture_default_str();
  app.add_option("--robust", cli.robust,
                 "none, huber or cauchy (default: none; with --model auto, Cauchy when the "
                 "residuals show outliers)");
  app.add_option("--robust-scale", cli.options.robust_scale, "δ of the robust loss")
      ->capture_default_str();
  app.add_option("--epsilon", cli.options.epsilon, "ε of log(ε + f), sr⁻¹")->capture_default_str();
  app.add_option("--starts", cli.options.starts, "starting points")->capture_default_str();
  app.add_option("--refine", cli.options.refine, "of which refined")->capture_default_str();
  app.add_option("--threads", cli.options.threads, "0: every core")->capture_default_str();
  app.add_option("--report", cli.report, "brief or full (to stderr)")->capture_default_str();
  app.add_option("--export-merl", cli.req.merl, "write the fit as a MERL binary table (isotropic)");
  app.add_option("--export-mitsuba", cli.req.mitsuba, "write the fit as a Mitsuba 3 BSDF (XML)");
  app.add_option("--export-pbrt", cli.req.pbrt, "write the fit as pbrt-v4 material lines");
  app.add_option("--plot", cli.req.plot_dir, "write slices.png and spheres.png into this folder");
  app.add_option("--from", cli.from, "export or plot this result JSON instead of fitting");
  app.add_option("--outliers", cli.outliers,
                 "with --model auto: write the samples its robust fit down-weighted here, as a "
                 "sample file with their index, line and weight");
  app.add_option("--store", cli.store_path, "read the samples of a run from this goniod store");
  app.add_option("--run", cli.store_run, "the run of --store: its id or uuid");
}

// The steps of main return the exit status: 0 to go on (or for success at the end), else
// the code to exit with, the reason said on stderr by fail().
int fail(const std::string& why, int code = 1) {
  std::fprintf(stderr, "gonio-fit: %s\n", why.c_str());
  return code;
}

// --store and --run come together, and without SAMPLES.csv, --from or --eval.
int check_store_options(const Cli& cli) {
  if (!cli.store_path.empty()) {
    if (!cli.samples_path.empty()) return fail("--store and SAMPLES.csv exclude each other", 2);
    if (!cli.from.empty() || !cli.eval_result.empty())
      return fail("--store reads samples to fit; --from and --eval take sample files", 2);
    if (cli.store_run.empty()) return fail("--store needs --run ID", 2);
  } else if (!cli.store_run.empty()) {
    return fail("--run needs --store FILE", 2);
  }
  return 0;
}

// --from: the exports and plots of an existing result, with the samples for --plot from
// SAMPLES.csv or the result's "samples".
int export_from_result(const Cli& cli) {
  if (!cli.model_name.empty()) return fail("--from and --model exclude each other", 2);
  if (!cli.eval_result.empty()) return fail("--from and --eval exclude each other", 2);
  if (!cli.req.any())
    return fail("--from needs --export-merl, --export-mitsuba, --export-pbrt or --plot", 2);
  auto loaded = read_result(cli.from);
  if (!loaded) return fail(loaded.error().message);
  std::optional<brdf::FitData> data;
  if (!cli.req.plot_dir.empty()) {
    const std::string path = cli.samples_path.empty() ? loaded->samples : cli.samples_path;
    if (path.empty())
      return fail("--plot with --from: give SAMPLES.csv (" + cli.from + " names no samples)", 2);
    auto d = brdf::read_fit_data(path);
    if (!d) return fail(d.error().message);
    data = std::move(*d);
  }
  auto r = run_exports(cli.req, loaded->model, loaded->params, data ? &*data : nullptr);
  return r ? 0 : fail(r.error().message);
}

// The options of a fit: a model, a known report, loss and robust loss, valid FitOptions.
int complete_fit_options(Cli& cli) {
  if (cli.model_name.empty()) return fail("--model NAME|auto is needed to fit", 2);
  if (!cli.outliers.empty() && cli.model_name != "auto")
    return fail("--outliers " + cli.outliers +
                    ": only with --model auto (its robust fit says "
                    "which samples it down-weighted)",
                2);
  if (cli.report != "brief" && cli.report != "full") return fail("--report: brief or full", 2);
  auto l = brdf::parse_fit_loss(cli.loss);
  if (!l) return fail(l.error().message, 2);
  auto rb = brdf::parse_robust_loss(cli.robust.empty() ? "none" : cli.robust);
  if (!rb) return fail(rb.error().message, 2);
  cli.options.loss = *l;
  cli.options.robust = *rb;
  if (auto v = cli.options.validate(); !v) return fail(v.error().message, 2);
  return 0;
}

// A fit's result JSON, and its model and parameters for the exports.
struct Fitted {
  ordered_json json;
  std::string model;
  std::vector<double> params;
  brdf::Outliers outliers;  // of --model auto
};

// The fit of --model (the model chosen with auto), its report on stderr.
int fit_model(const Cli& cli, const brdf::FitData& data, Fitted* out) {
  const bool full = cli.report == "full";
  if (cli.model_name == "auto") {
    brdf::SelectionOptions so;
    so.fit = cli.options;
    so.detect_outliers = cli.robust.empty();  // a --robust given is the user's choice
    auto sel = brdf::select_model(data, so);
    if (!sel) return fail(sel.error().message);
    out->json = brdf::fit_result_json(*sel, &data);
    std::fputs(full ? sel->fit.full_report().c_str() : sel->fit.brief_report().c_str(), stderr);
    std::fputs(sel->reason.c_str(), stderr);
    out->model = sel->fit.model;
    out->params = sel->fit.params;
    out->outliers = std::move(sel->outliers);
    return 0;
  }
  auto model = brdf::make_model(cli.model_name);
  if (!model) return fail(model.error().message, 2);
  auto s = brdf::fit(*model, data, cli.options);
  if (!s) return fail(s.error().message);
  out->json = brdf::fit_result_json(*s);
  out->model = s->model;
  out->params = s->params;
  std::fputs(full ? s->full_report().c_str() : s->brief_report().c_str(), stderr);
  return 0;
}

// --outliers FILE: the samples that the chosen fit down-weighted below half weight, as a
// sample file (docs/reference.md §5.1): their values as read (written with 17 significant
// digits, so the same doubles; comments are not kept), their extra columns, and three
// more: index (in the data, as the result's "index"), line (in the sample file; the row of a
// store's run) and robust_weight (each with "fit_" in front if the file has a column of that
// name). No rows when the chosen fit is not robust.
int write_outliers(const std::string& path, const brdf::SampleSet& all, const brdf::Outliers& o) {
  brdf::SampleSet out;
  out.origin = path;
  out.has_brdf = all.has_brdf;
  out.has_sigma = all.has_sigma;
  out.has_weight = all.has_weight;
  out.has_channel = all.has_channel;
  out.has_sigma_sys = all.has_sigma_sys;
  out.extra_columns = all.extra_columns;
  for (std::string c : {"index", "line", "robust_weight"}) {
    // A name the file's own columns already have gets "fit_" in front until it is new.
    while (std::find(out.extra_columns.begin(), out.extra_columns.end(), c) !=
           out.extra_columns.end())
      c = "fit_" + c;
    out.extra_columns.push_back(std::move(c));
  }
  for (std::size_t k = 0; k < o.down_weighted.size(); ++k) {
    const std::size_t i = o.down_weighted[k];
    if (i >= all.samples.size()) return fail(fmt::format("--outliers: no sample {}", i));
    out.samples.push_back(all.samples[i]);
    std::vector<std::string> extras =
        i < all.extra_values.size() ? all.extra_values[i] : std::vector<std::string>{};
    extras.push_back(std::to_string(i));
    extras.push_back(std::to_string(all.samples[i].line));
    extras.push_back(fmt::format("{:.6g}", o.weights[k]));
    out.extra_values.push_back(std::move(extras));
  }
  if (auto w = brdf::write_sample_file(path, out); !w) return fail(w.error().message);
  std::fprintf(stderr, "gonio-fit: %s: %zu down-weighted samples%s\n", path.c_str(),
               out.samples.size(), o.robust ? "" : " (the chosen fit is not robust)");
  return 0;
}

// The result JSON to -o, or to stdout.
int write_result(const Cli& cli, const ordered_json& j) {
  const std::string text = j.dump(2) + "\n";
  if (cli.output.empty()) {
    std::fputs(text.c_str(), stdout);
    return 0;
  }
  std::ofstream out(cli.output, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) return fail(cli.output + ": cannot write");
  return 0;
}

// gonio-fit reads its sample file once and exits: it maps it (SampleReadOptions::map_file).
brdf::SampleReadOptions mapped_read() {
  brdf::SampleReadOptions o;
  o.map_file = true;
  return o;
}

// A fit of the samples of SAMPLES.csv or of --store: the result, then the exports asked for.
int fit_samples(const Cli& cli) {
  ordered_json store_info;
  // The rows as read are kept only for --outliers, which writes some of them back, and for a
  // store; a sample file is otherwise read straight into the fitter's arrays.
  std::optional<brdf::SampleSet> samples;
  Result<brdf::FitData> data;
  if (cli.store_path.empty() && cli.outliers.empty()) {
    data = brdf::read_fit_data(cli.samples_path, mapped_read());
  } else {
    auto read = cli.store_path.empty()
                    ? brdf::read_sample_file(cli.samples_path, mapped_read())
                    : read_store_samples(cli.store_path, cli.store_run, store_info);
    if (!read) return fail(read.error().message);
    samples = std::move(*read);
    data = brdf::make_fit_data(*samples);
  }
  if (!data) return fail(data.error().message);
  Fitted fitted;
  if (int code = fit_model(cli, *data, &fitted)) return code;
  if (cli.store_path.empty())
    fitted.json["samples"] = cli.samples_path;
  else
    fitted.json["store"] = store_info;
  if (int code = write_result(cli, fitted.json)) return code;
  if (!cli.outliers.empty())
    if (int code = write_outliers(cli.outliers, *samples, fitted.outliers)) return code;
  if (cli.req.any()) {
    auto model = brdf::make_model(fitted.model);
    if (!model) return fail(model.error().message);
    auto r = run_exports(cli.req, *model, fitted.params, &*data);
    if (!r) return fail(r.error().message);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Ceres logs through glog; gonio-fit reports rank deficiency and the like itself.
  google::InitGoogleLogging(argv[0]);
  FLAGS_minloglevel = 3;

  CLI::App app{"gonio-fit: fit a BRDF model to measured samples"};
  Cli cli;
  add_options(app, cli);
  CLI11_PARSE(app, argc, argv);

  if (int code = check_store_options(cli)) return code;
  if (!cli.outliers.empty() && (!cli.from.empty() || !cli.eval_result.empty()))
    return fail("--outliers " + cli.outliers +
                    ": only with a fit (--model auto), not with "
                    "--from or --eval",
                2);
  if (!cli.from.empty()) return export_from_result(cli);
  if (cli.samples_path.empty() && cli.store_path.empty())
    return fail("a sample file (or --store FILE --run ID) is needed", 2);
  if (!cli.eval_result.empty()) {
    auto r = evaluate(cli.eval_result, cli.samples_path);
    return r ? 0 : fail(r.error().message);
  }
  if (int code = complete_fit_options(cli)) return code;
  return fit_samples(cli);
}
