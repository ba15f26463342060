#include "fit_bench.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "fit_bench_data.h"
#include "gonio/brdf/factory.h"
#include "machine_info.h"

extern char** environ;

namespace gonio::bench {
namespace {

using Clock = std::chrono::steady_clock;
using KeyValues = std::map<std::string, std::vector<std::string>>;

// The held-out log-RMSE below which a hard material counts as fitted: the noise of one
// measurement (1 %). A fit that found the right lobe is far below it (its error is the
// noise averaged over thousands of samples); one that missed the peak is far above.
constexpr double kSuccessLogRmse = 0.01;

// One way of running gonio's fitter.
struct Setting {
  std::string label;
  std::vector<std::string> args;  // for the --fit-one child
};

// Every main material's model has hand-written derivatives (brdf/fit/include/gonio/brdf/
// fitter.h lists the families), so each gets the Jets and the Ceres refinement as variants.
std::vector<Setting> gonio_settings(bool all) {
  std::vector<Setting> s = {{"gonio", {}}};
  if (!all) return s;
  s.push_back({"gonio, Jets (no hand-written Jacobian)", {"--jets"}});
  s.push_back({"gonio, Ceres for the refinement on all samples", {"--ceres-refinement"}});
  s.push_back({"gonio, DENSE_QR throughout", {"--solver", "qr"}});
  s.push_back({"gonio, DENSE_NORMAL_CHOLESKY throughout", {"--solver", "cholesky"}});
  s.push_back({"gonio, no subsample for the starts", {"--start-subsample", "0"}});
  s.push_back({"gonio, 1 thread", {"--threads", "1"}});
  s.push_back({"gonio, relative loss", {"--loss", "relative"}});
  return s;
}

std::vector<Material> main_materials(bool quick) {
  std::vector<Material> m = {
      {"plastic-ggx", "lambert+ggx", {0.3, 0.6, 0.12}, 85.0, 0.01, 11},
      {"plastic-beckmann", "lambert+beckmann", {0.2, 0.5, 0.08}, 85.0, 0.01, 12},
      {"glossy-blinn-phong", "lambert+blinn_phong", {0.25, 0.4, 200.0}, 85.0, 0.01, 13},
      // A Schlick and a dielectric Fresnel term: F rises over the grazing half of the data.
      {"plastic-ggx-schlick", "lambert+ggx_schlick", {0.3, 0.8, 0.12, 0.05}, 85.0, 0.01, 14},
      {"coating-ggx-dielectric", "lambert+ggx_dielectric", {0.2, 0.9, 0.08, 1.5}, 85.0, 0.01, 15},
      // An aluminium-like conductor, index 1.2 + 7i (F0 = 0.91: F rises over the grazing data).
      {"metal-ggx-conductor", "lambert+ggx_conductor", {0.02, 0.9, 0.15, 1.2, 7.0}, 85.0, 0.01, 16},
      {"plastic-beckmann-schlick",
       "lambert+beckmann_schlick",
       {0.25, 0.7, 0.1, 0.1},
       85.0,
       0.01,
       17},
      // Brushed: α 0.06 across the brushing, 0.25 along it, the lobe's axes turned by 30°.
      {"brushed-ggx-aniso", "lambert+ggx_aniso", {0.1, 0.7, 0.06, 0.25, 30.0}, 85.0, 0.01, 18},
      {"satin-ward", "lambert+ward", {0.3, 0.5, 0.15}, 85.0, 0.01, 19},
  };
  if (quick) m.resize(1);
  return m;
}

// Near-mirror metals (GGX α 0.005 to 0.02, Beckmann 0.01), exponents of 10⁴, data up to
// θ = 89.5°, and a conductor whose Fresnel term varies strongly with angle.
std::vector<Material> hard_materials(bool quick) {
  std::vector<Material> m = {
      {"metal ggx a=0.005", "lambert+ggx", {0.01, 0.9, 0.005}, 85.0, 0.01, 21},
      {"metal ggx a=0.01", "lambert+ggx", {0.02, 0.8, 0.01}, 85.0, 0.01, 22},
      {"metal ggx a=0.02", "lambert+ggx", {0.01, 1.0, 0.02}, 85.0, 0.01, 23},
      {"metal ggx a=0.005, to 89.5 deg", "lambert+ggx", {0.01, 0.9, 0.005}, 89.5, 0.01, 24},
      {"metal ggx a=0.01, to 89.5 deg", "lambert+ggx", {0.005, 0.95, 0.01}, 89.5, 0.01, 25},
      {"metal beckmann a=0.01", "lambert+beckmann", {0.01, 0.9, 0.01}, 85.0, 0.01, 26},
      {"blinn-phong n=1e4", "lambert+blinn_phong", {0.02, 0.8, 1e4}, 85.0, 0.01, 27},
      {"blinn-phong n=1e4, to 89.5 deg", "lambert+blinn_phong", {0.05, 0.6, 1e4}, 89.5, 0.01, 28},
      {"rough ggx a=0.5, to 89.5 deg", "lambert+ggx", {0.1, 0.8, 0.5}, 89.5, 0.01, 29},
      {"beckmann a=0.3, to 89.5 deg", "lambert+beckmann", {0.3, 0.3, 0.3}, 89.5, 0.01, 30},
      // A conductor of index 1.5 + 2i (F0 = 0.41), where F's rise with angle is large.
      {"conductor ggx n=1.5+2i",
       "lambert+ggx_conductor",
       {0.02, 0.9, 0.15, 1.5, 2.0},
       85.0,
       0.01,
       31},
  };
  if (quick) m.resize(2);
  return m;
}

struct ProcessTimes {
  double wall_s = 0;
  double cpu_s = 0;  // user + system, all threads
};

// The last non-empty line of a child's stderr file, for the message when it failed.
std::string last_line(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

// Runs argv as a child process and waits; the wall time from spawn to exit and the CPU
// time the child used (the machine is shared, so CPU time is the steadier figure). With
// err_path the child's stderr goes to that file (gonio-fit's report, not the progress), with
// out_path its stdout (not the tables).
Result<ProcessTimes> run_process(const std::vector<std::string>& argv,
                                 const std::string& err_path = "",
                                 const std::string& out_path = "") {
  std::vector<char*> args;
  for (const std::string& a : argv)
    args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!err_path.empty())
    posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
  if (!out_path.empty())
    posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
  const auto t0 = Clock::now();
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return make_error(ErrorCode::kIo, "cannot start {}: {}", argv[0], std::strerror(rc));
  int status = 0;
  struct rusage ru {};
  if (wait4(pid, &status, 0, &ru) != pid)
    return make_error(ErrorCode::kIo, "{}: wait4 failed", argv[0]);
  ProcessTimes wall;
  wall.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  wall.cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
               1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return make_error(ErrorCode::kInternal, "{} {}: exited with status {}{}", argv[0],
                      argv.size() > 1 ? argv[1] : "", status,
                      err_path.empty() ? "" : ": " + last_line(err_path));
  return wall;
}

Result<KeyValues> read_key_values(const std::string& path) {
  std::ifstream in(path);
  if (!in) return make_error(ErrorCode::kIo, "{}: cannot open the child's result", path);
  KeyValues kv;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key, v;
    words >> key;
    while (words >> v)
      kv[key].push_back(v);
  }
  return kv;
}

double number(const KeyValues& kv, const std::string& key, std::size_t i = 0) {
  const auto it = kv.find(key);
  if (it == kv.end() || it->second.size() <= i) return std::nan("");
  return std::strtod(it->second[i].c_str(), nullptr);
}

struct Outcome {
  std::string setting;
  bool ran = false;
  std::string error;
  double wall_s = 0;      // the whole process
  double cpu_s = 0;       // its CPU time, user + system
  double fit_s = 0;       // the fit alone (gonio: fit(); scipy: start + least_squares)
  double read_s = 0;      // sample-file rows: scipy's loadtxt; gonio-fit's wall − fit
  double select_s = 0;    // gonio-fit --model auto: the whole selection, its final fit included
  std::string model;      // the model fitted (--model auto: the one it chose)
  double import_s = 0;    // scipy: importing numpy and scipy
  double startup_s = 0;   // scipy: the interpreter before the script's first line; gonio-fit:
                          // its start-up alone (gonio_fit_startup)
  double iterations = 0;  // gonio: Ceres iterations of the winner; scipy: nfev
  std::string termination;
  std::vector<double> params;
  HeldOutError err;
};

struct Row {
  Material material;
  std::size_t n = 0;
  std::vector<Outcome> gonio;
  Outcome scipy;
};

// A sample-file row: gonio-fit and the scipy script, each reading the same CSV.
struct CsvRow {
  Material material;
  std::size_t n = 0;
  Outcome gonio;  // the fastest of the runs
  Outcome scipy;
  double gonio_spread = 1, scipy_spread = 1;  // slowest / fastest wall time of the runs
};

// A --model auto row: the choice, and gonio-fit with the true model on the same file.
struct AutoRow {
  Material material;
  std::size_t n = 0;
  Outcome chosen;
  Outcome named;
};

// Runs `argv`, a fit that writes its key = value result to `result`: the result's keys (the
// file removed), with the fit's wall and CPU time in `o`; nullopt with the error in `o`.
std::optional<KeyValues> run_fit(const std::vector<std::string>& argv, const std::string& result,
                                 Outcome& o) {
  auto wall = run_process(argv);
  if (!wall) {
    o.error = wall.error().message;
    return std::nullopt;
  }
  auto kv = read_key_values(result);
  std::filesystem::remove(result);
  if (!kv) {
    o.error = kv.error().message;
    return std::nullopt;
  }
  o.ran = true;
  o.wall_s = wall->wall_s;
  o.cpu_s = wall->cpu_s;
  return std::move(*kv);
}

Outcome run_gonio(const FitBenchConfig& c, const Setting& s, const std::string& data,
                  const brdf::Model& model, const SampleSetPair& samples) {
  Outcome o;
  o.setting = s.label;
  const std::string result = data + ".gonio.txt";
  std::vector<std::string> argv = {c.self,       "--fit-one", data,  "--model",
                                   model.name(), "--result",  result};
  argv.insert(argv.end(), s.args.begin(), s.args.end());
  const auto kv = run_fit(argv, result, o);
  if (!kv) return o;
  o.fit_s = number(*kv, "t_fit");
  o.iterations = number(*kv, "iterations");
  o.termination = kv->count("termination") ? kv->at("termination").at(0) : "?";
  for (std::size_t j = 0; j < static_cast<std::size_t>(model.num_parameters()); ++j)
    o.params.push_back(number(*kv, "params", j));
  o.err = held_out_error(model, o.params, samples.held_out);
  return o;
}

// The scipy script on the binary data file, or with csv on a sample file (its --csv mode).
Outcome run_scipy(const FitBenchConfig& c, const std::string& data, const brdf::Model& model,
                  const SampleSetPair& samples, bool csv = false) {
  Outcome o;
  o.setting = "scipy least_squares";
  o.model = model.name();
  const std::string result = data + ".scipy.txt";
  std::vector<std::string> argv = {c.python, c.scipy_script, data, model.name(), result};
  if (csv) argv.insert(argv.begin() + 2, "--csv");
  const auto kv = run_fit(argv, result, o);
  if (!kv) return o;
  o.read_s = number(*kv, "t_read");
  o.fit_s = number(*kv, "t_start") + number(*kv, "t_fit");
  o.import_s = number(*kv, "t_import");
  o.startup_s = o.wall_s - number(*kv, "t_script");
  o.iterations = number(*kv, "nfev");
  o.termination = fmt::format("status {}", kv->count("status") ? kv->at("status").at(0) : "?");
  for (std::size_t j = 0; j < static_cast<std::size_t>(model.num_parameters()); ++j)
    o.params.push_back(number(*kv, "params", j));
  o.err = held_out_error(model, o.params, samples.held_out);
  return o;
}

// The result JSON of gonio-fit (docs/reference.md §5.3) into o: the model, its parameters in
// the model's order (ordered_json keeps the file's order, which is the model's), the times.
void read_fit_result(const nlohmann::ordered_json& j, Outcome& o) {
  o.model = j.value("model", "");
  for (const auto& [name, v] : j.at("params").items())
    o.params.push_back(v.get<double>());
  o.fit_s = j.value("time_s", 0.0);
  o.iterations = j.value("iterations", 0.0);
  o.termination = j.value("termination", "?");
  o.select_s = j.contains("selection") ? j["selection"].value("time_s", 0.0) : 0.0;
  o.read_s = o.wall_s - o.startup_s - (o.select_s > 0 ? o.select_s : o.fit_s);
}

// gonio-fit's start-up alone: `gonio-fit --help`, the best of 5 (the loader and the static
// initialisers of the libraries it links; no sample is read).
double gonio_fit_startup(const FitBenchConfig& c) {
  double best = HUGE_VAL;
  for (int k = 0; k < 5; ++k)
    if (auto t = run_process({c.gonio_fit, "--help"}, "/dev/null", "/dev/null"))
      best = std::min(best, t->wall_s);
  return best;
}

// The product as a lab runs it, `gonio-fit FILE.csv --model NAME -o OUT.json` (NAME may be
// auto), timed from spawn to exit; the held-out error of the model in the result.
Outcome run_gonio_fit(const FitBenchConfig& c, const std::string& csv,
                      const std::string& model_name, const SampleSetPair& samples,
                      double startup_s) {
  Outcome o;
  o.setting = "gonio-fit --model " + model_name;
  o.startup_s = startup_s;
  const std::string json = csv + ".json", log = csv + ".log";
  auto wall = run_process({c.gonio_fit, csv, "--model", model_name, "-o", json}, log);
  std::filesystem::remove(log);
  if (!wall) {
    o.error = wall.error().message;
    return o;
  }
  std::ifstream in(json);
  const auto j = nlohmann::ordered_json::parse(in, nullptr, false);
  in.close();
  std::filesystem::remove(json);
  if (j.is_discarded() || !j.contains("params")) {
    o.error = json + ": not a fit result";
    return o;
  }
  o.ran = true;
  o.wall_s = wall->wall_s;
  o.cpu_s = wall->cpu_s;
  read_fit_result(j, o);
  auto model = brdf::make_model(o.model);
  if (!model || o.params.size() != static_cast<std::size_t>(model->num_parameters())) {
    o.ran = false;
    o.error = "the result's model " + o.model + " and its parameters do not match";
    return o;
  }
  o.err = held_out_error(*model, o.params, samples.held_out);
  return o;
}

// The largest relative difference between gonio's model and the scipy script's on the
// held-out directions, at the true parameters: both must compute the same formula.
Result<double> formula_check(const FitBenchConfig& c, const std::string& data,
                             const brdf::Model& model, const Material& m,
                             const SampleSetPair& samples) {
  const std::string values = data + ".values";
  std::string p;
  for (double v : m.truth)
    p += fmt::format("{}{:.17g}", p.empty() ? "" : ",", v);
  GONIO_TRY(run_process({c.python, c.scipy_script, "--eval", data, model.name(), p, values}));
  std::ifstream in(values, std::ios::binary);
  std::vector<double> py(samples.held_out.size());
  in.read(reinterpret_cast<char*>(py.data()), static_cast<std::streamsize>(py.size() * 8));
  if (!in) return make_error(ErrorCode::kIo, "{}: short", values);
  std::filesystem::remove(values);
  double worst = 0;
  for (std::size_t i = 0; i < py.size(); ++i) {
    const double g = model.eval(m.truth.data(), samples.held_out.wi[i], samples.held_out.wo[i]);
    worst = std::max(worst, std::abs(py[i] - g) / std::max(std::abs(g), 1e-300));
  }
  return worst;
}

std::string fmt_n(std::size_t n) {
  if (n >= 1000000) return fmt::format("{:.3g}e6", static_cast<double>(n) / 1e6);
  return fmt::format("{}", n);
}

std::string fmt_params(const std::vector<double>& p) {
  std::string s;
  for (double v : p)
    s += fmt::format("{}{:.4g}", s.empty() ? "" : ", ", v);
  return s;
}

std::string today() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", std::localtime(&t));
  return buf;
}

class Report {
 public:
  void line(const std::string& s) {
    std::fputs((s + "\n").c_str(), stdout);
    std::fflush(stdout);
    text_ += s + "\n";
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

void main_table_header(Report& r) {
  r.line(
      "| material | n | fitter | wall s | CPU s | fit s | held-out log-RMSE | held-out rel RMS | "
      "iter / nfev | scipy wall / this wall | scipy CPU / this CPU | this error / scipy error |");
  r.line("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
}

void main_table_rows(Report& r, const Row& row) {
  auto cells = [&](const Outcome& o, bool is_scipy) {
    if (!o.ran)
      return fmt::format("| {} | {} | {} | failed: {} |||||||||", row.material.label, fmt_n(row.n),
                         o.setting, o.error);
    std::string speed = "", cpu = "", ratio = "";
    if (!is_scipy && row.scipy.ran) {
      speed = fmt::format("{:.1f}", row.scipy.wall_s / o.wall_s);
      cpu = fmt::format("{:.1f}", row.scipy.cpu_s / o.cpu_s);
      ratio = fmt::format("{:.4f}", o.err.log_rmse / row.scipy.err.log_rmse);
    }
    std::string setting = o.setting;
    if (is_scipy)
      setting += fmt::format(" (start-up {:.2f} s, imports {:.2f} s)", o.startup_s, o.import_s);
    return fmt::format(
        "| {} | {} | {} | {:.3f} | {:.3f} | {:.3f} | {:.3g} | {:.3g} | {:.0f} | {} | {} | {} |",
        row.material.label, fmt_n(row.n), setting, o.wall_s, o.cpu_s, o.fit_s, o.err.log_rmse,
        o.err.rel_rms, o.iterations, speed, cpu, ratio);
  };
  for (const Outcome& o : row.gonio)
    r.line(cells(o, false));
  if (row.scipy.ran || !row.scipy.error.empty()) r.line(cells(row.scipy, true));
}

// The material passes the --materials filter.
bool selected(const FitBenchConfig& c, const Material& m) {
  if (c.materials.empty()) return true;
  return std::any_of(c.materials.begin(), c.materials.end(), [&](const std::string& w) {
    return m.label.find(w) != std::string::npos || m.model.find(w) != std::string::npos;
  });
}

bool fitted(const Outcome& o) {
  return o.ran && o.err.log_rmse < kSuccessLogRmse;
}

}  // namespace

// What the main tables give the goals: their rows, and how many of their fits did not run.
struct MainTable {
  std::vector<Row> rows;
  std::vector<CsvRow> csv;
  std::vector<AutoRow> autos;
  std::vector<std::string> checks, floors;
  double gonio_fit_startup_s = 0;
  int csv_runs = 1;  // runs of each side per CsvRow
  int failures = 0;
};

int failures(const Outcome& o) {
  return o.ran ? 0 : 1;
}

// The binary-file rows of one material and size: gonio's --fit-one child in each setting and
// the scipy script, both on the data file; the formula check at the smallest size and the
// floor at the largest.
void binary_rows(const FitBenchConfig& c, const std::string& data_path, const brdf::Model& model,
                 const Material& m, std::size_t n, const SampleSetPair& samples, MainTable& out,
                 Report& r) {
  Row row{m, n, {}, {}};
  const bool largest = n == *std::max_element(c.sizes.begin(), c.sizes.end());
  if (c.binary) {
    for (const Setting& s : gonio_settings(c.all_settings && !c.quick && (largest || n >= 100000)))
      row.gonio.push_back(run_gonio(c, s, data_path, model, samples));
    if (c.scipy) row.scipy = run_scipy(c, data_path, model, samples);
  }
  if (c.scipy && n == c.sizes.front()) {
    auto worst = formula_check(c, data_path, model, m, samples);
    out.checks.push_back(worst ? fmt::format("{}: {:.2g}", m.model, *worst)
                               : fmt::format("{}: failed: {}", m.model, worst.error().message));
  }
  if (largest)
    out.floors.push_back(fmt::format(
        "{} at n = {}: {:.1f} ms ({:.1f} ns a sample)", m.model, fmt_n(n),
        1e3 * one_pass_seconds(model, m.truth, samples.fit, 5),
        1e9 * one_pass_seconds(model, m.truth, samples.fit, 3) / static_cast<double>(n)));
  if (!c.binary) return;
  for (const Outcome& o : row.gonio)
    out.failures += failures(o);
  if (c.scipy) out.failures += failures(row.scipy);
  main_table_rows(r, row);
  out.rows.push_back(std::move(row));
}

// The sample-file row of one material and size: the fit rows written as a CSV sample file,
// gonio-fit and the scipy script's --csv mode on it.
Result<void> csv_row(const FitBenchConfig& c, const std::string& csv_path, const brdf::Model& model,
                     const Material& m, std::size_t n, const SampleSetPair& samples,
                     MainTable& out) {
  GONIO_TRY(write_sample_csv(csv_path, samples.fit));
  CsvRow row{m, n, {}, {}};
  // The fastest run of each side, the runs taken in turn so that both see the same machine;
  // a failed run is the row's outcome.
  auto keep = [](Outcome run, Outcome* best, double* slowest) {
    if (!best->ran && !best->error.empty()) return;  // an earlier run failed
    if (!run.ran) {
      *best = std::move(run);
      return;
    }
    *slowest = std::max(*slowest, run.wall_s);
    if (!best->ran || run.wall_s < best->wall_s) *best = std::move(run);
  };
  double gonio_slowest = 0, scipy_slowest = 0;
  for (int k = 0; k < std::max(1, c.csv_runs); ++k) {
    keep(run_gonio_fit(c, csv_path, m.model, samples, out.gonio_fit_startup_s), &row.gonio,
         &gonio_slowest);
    if (c.scipy) keep(run_scipy(c, csv_path, model, samples, true), &row.scipy, &scipy_slowest);
  }
  if (row.gonio.ran && row.gonio.wall_s > 0) row.gonio_spread = gonio_slowest / row.gonio.wall_s;
  if (row.scipy.ran && row.scipy.wall_s > 0) row.scipy_spread = scipy_slowest / row.scipy.wall_s;
  out.failures += failures(row.gonio);
  if (c.scipy) out.failures += failures(row.scipy);
  out.csv.push_back(std::move(row));
  return {};
}

// A paragraph and its list of items.
void bullet_list(Report& r, const std::string& title, const std::vector<std::string>& items) {
  r.line("");
  r.line(title);
  for (const std::string& i : items)
    r.line("- " + i);
}

void floors_and_checks(const FitBenchConfig& c, const MainTable& t, Report& r) {
  bullet_list(r,
              "Floor of the machine, one pass of the model in double over all samples, one "
              "thread (best of 5):",
              t.floors);
  if (c.scipy)
    bullet_list(r,
                "Formula check, the largest relative difference between gonio's model and the "
                "scipy script's on the held-out directions at the true parameters:",
                t.checks);
}

// Section 1: speed against error on the main materials, the binary-file rows (printed as they
// come) and the sample-file rows (collected for csv_section), with the machine's floor and
// the formula check.
Result<MainTable> main_section(const FitBenchConfig& c, const std::string& data_path, Report& r) {
  MainTable out;
  r.line("## Fit time against held-out error: binary data file, the fit alone");
  r.line("");
  if (c.binary) main_table_header(r);
  const std::string csv_path = data_path + ".csv";
  if (c.csv) out.gonio_fit_startup_s = gonio_fit_startup(c);
  out.csv_runs = std::max(1, c.csv_runs);
  // --quick with --materials: the chosen materials at the quick sizes, not only the first.
  for (const Material& m : main_materials(c.quick && c.materials.empty())) {
    if (!selected(c, m)) continue;
    auto model = brdf::make_model(m.model);
    if (!model) return make_error(model.error());
    for (std::size_t n : c.sizes) {
      std::fprintf(stderr, "%s, n = %zu ...\n", m.label.c_str(), n);
      const SampleSetPair samples = make_samples(*model, m, n, c.held_out);
      if (auto w = write_data_file(data_path, samples); !w) return make_error(w.error());
      binary_rows(c, data_path, *model, m, n, samples, out, r);
      if (c.csv) GONIO_TRY(csv_row(c, csv_path, *model, m, n, samples, out));
    }
  }
  if (!c.keep_data) std::filesystem::remove(csv_path);
  floors_and_checks(c, out, r);
  return out;
}

double ratio(double a, double b) {
  return b > 0 ? a / b : std::nan("");
}

// The goal for a sample-file row: 5x scipy's wall time at <= 1.01x its held-out error.
bool csv_goal_met(const CsvRow& row) {
  return row.gonio.ran && row.scipy.ran && ratio(row.scipy.wall_s, row.gonio.wall_s) >= 5.0 &&
         ratio(row.gonio.err.log_rmse, row.scipy.err.log_rmse) <= 1.01;
}

std::string csv_table_line(const CsvRow& row) {
  const Outcome &g = row.gonio, &s = row.scipy;
  const std::string head =
      fmt::format("| {} | {} | {} |", row.material.label, row.material.model, fmt_n(row.n));
  if (!g.ran || !s.ran)
    return fmt::format("{} failed: {} {} ||||||||||||", head, g.ran ? "" : "gonio-fit: " + g.error,
                       s.ran ? "" : "scipy: " + s.error);
  return fmt::format(
      "{} {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.3g} | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.3g} "
      "| {:.1f} | {:.1f} | {:.4f} | {:.2f} / {:.2f} | {} |",
      head, g.wall_s, g.cpu_s, g.fit_s, g.read_s, g.err.log_rmse, s.wall_s, s.cpu_s, s.read_s,
      s.fit_s, s.err.log_rmse, ratio(s.wall_s, g.wall_s), ratio(s.cpu_s, g.cpu_s),
      ratio(g.err.log_rmse, s.err.log_rmse), row.gonio_spread, row.scipy_spread,
      csv_goal_met(row) ? "yes" : "**no**");
}

// Section 1b: the sample-file rows, the table the speed goal is judged on.
void csv_section(const MainTable& t, Report& r) {
  r.line("");
  r.line("## Whole process on a CSV sample file: gonio-fit against the scipy script");
  r.line("");
  r.line(fmt::format(
      "gonio: `gonio-fit FILE.csv --model NAME -o OUT.json`, fit s = the result's time_s, read "
      "s = wall - fit - start-up (the read and writing the result), with gonio-fit's start-up "
      "alone (`gonio-fit --help`, best of 5) {:.3f} s; scipy: the script reading the CSV with "
      "numpy.loadtxt (read s, the angles to vectors included), fit s = start + least_squares. "
      "Each side ran {} times, in turn; the table has the fastest run of each, and the spread "
      "column the slowest run's wall time over the fastest's (gonio / scipy). "
      "Goal: scipy wall / gonio wall >= 5 at gonio error / scipy error <= 1.01.",
      t.gonio_fit_startup_s, t.csv_runs));
  r.line("");
  r.line(
      "| material | model | n | gonio wall s | gonio CPU s | gonio fit s | gonio read s | gonio "
      "log-RMSE | scipy wall s | scipy CPU s | scipy read s | scipy fit s | scipy log-RMSE | "
      "scipy wall / gonio wall | scipy CPU / gonio CPU | gonio error / scipy error | spread | "
      "goal met |");
  r.line(
      "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|");
  for (const CsvRow& row : t.csv)
    r.line(csv_table_line(row));
}

// Section 1c: `gonio-fit --model auto` on a sample file of each auto material, beside gonio-fit
// with the true model on the same file.
Result<void> auto_section(const FitBenchConfig& c, const std::string& data_path, MainTable& t,
                          Report& r) {
  r.line("");
  r.line(fmt::format("## gonio-fit --model auto on a CSV sample file, n = {} (goal: under 5 s)",
                     fmt_n(c.auto_size)));
  r.line("");
  r.line(
      "| material | true model | n | chosen | wall s | CPU s | selection s | held-out log-RMSE | "
      "--model TRUE: wall s, log-RMSE | auto error / true-model error | under 5 s |");
  r.line("|---|---|---:|---|---:|---:|---:|---:|---|---:|---|");
  const std::string csv_path = data_path + ".auto.csv";
  for (const Material& m : main_materials(false)) {
    if (std::find(c.auto_materials.begin(), c.auto_materials.end(), m.label) ==
        c.auto_materials.end())
      continue;
    auto model = brdf::make_model(m.model);
    if (!model) return make_error(model.error());
    std::fprintf(stderr, "auto: %s, n = %zu ...\n", m.label.c_str(), c.auto_size);
    const SampleSetPair samples = make_samples(*model, m, c.auto_size, c.held_out);
    GONIO_TRY(write_sample_csv(csv_path, samples.fit));
    AutoRow row{m, c.auto_size, run_gonio_fit(c, csv_path, "auto", samples, 0),
                run_gonio_fit(c, csv_path, m.model, samples, 0)};
    t.failures += failures(row.chosen) + failures(row.named);
    const Outcome &a = row.chosen, &n = row.named;
    if (!a.ran || !n.ran)
      r.line(fmt::format("| {} | {} | {} | failed: {} {} |||||||", m.label, m.model, fmt_n(row.n),
                         a.error, n.error));
    else
      r.line(fmt::format(
          "| {} | {} | {} | {} | {:.3f} | {:.3f} | {:.3f} | {:.3g} | {:.3f}, {:.3g} | {:.4f} | {} "
          "|",
          m.label, m.model, fmt_n(row.n), a.model, a.wall_s, a.cpu_s, a.select_s, a.err.log_rmse,
          n.wall_s, n.err.log_rmse, ratio(a.err.log_rmse, n.err.log_rmse),
          a.wall_s < 5.0 ? "yes" : "**no**"));
    t.autos.push_back(std::move(row));
  }
  std::filesystem::remove(csv_path);
  return {};
}

// Section 2: hard materials from an automatic start. Gives the materials scipy fitted and
// gonio did not.
Result<std::vector<std::string>> hard_section(const FitBenchConfig& c, const std::string& data_path,
                                              Report& r) {
  int hard_gonio = 0, hard_scipy = 0, hard_count = 0;
  std::vector<std::string> scipy_only;
  {
    r.line("");
    const std::size_t hard_n = c.quick ? std::min<std::size_t>(c.hard_size, 2000) : c.hard_size;
    r.line(
        fmt::format("## Hard materials, automatic start, n = {} (fitted: held-out log-RMSE < {})",
                    fmt_n(hard_n), kSuccessLogRmse));
    r.line("");
    r.line(
        "| material | model | truth | gonio wall s | gonio log-RMSE | gonio fit | scipy wall s "
        "| scipy log-RMSE | scipy fit |");
    r.line("|---|---|---|---:|---:|---|---:|---:|---|");
    for (const Material& m : hard_materials(c.quick)) {
      if (!selected(c, m)) continue;
      auto model = brdf::make_model(m.model);
      if (!model) return make_error(model.error());
      std::fprintf(stderr, "hard: %s ...\n", m.label.c_str());
      const SampleSetPair samples = make_samples(*model, m, hard_n, c.held_out);
      if (auto w = write_data_file(data_path, samples); !w) return make_error(w.error());
      const Outcome g = run_gonio(c, {"gonio", {}}, data_path, *model, samples);
      Outcome s;
      if (c.scipy) s = run_scipy(c, data_path, *model, samples);
      ++hard_count;
      hard_gonio += fitted(g) ? 1 : 0;
      hard_scipy += fitted(s) ? 1 : 0;
      if (fitted(s) && !fitted(g)) scipy_only.push_back(m.label);
      auto cell = [](const Outcome& o) {
        if (!o.ran) return fmt::format("– | – | {}", o.error.empty() ? "not run" : o.error);
        return fmt::format("{:.3f} | {:.3g} | {} ({})", o.wall_s, o.err.log_rmse,
                           fitted(o) ? "yes" : "**no**", fmt_params(o.params));
      };
      r.line(fmt::format("| {} | {} | {} | {} | {} |", m.label, m.model, fmt_params(m.truth),
                         cell(g), cell(s)));
    }
    r.line("");
    r.line(
        fmt::format("Fitted: gonio {} of {}, scipy {} of {}; fitted by scipy but not by gonio: {}.",
                    hard_gonio, hard_count, hard_scipy, hard_count,
                    scipy_only.empty() ? "none" : fmt::format("{}", fmt::join(scipy_only, ", "))));
  }

  return scipy_only;
}

// The binary rows' goal line: the smallest speed-ups of gonio's defaults and the largest
// error ratio.
void binary_goal(const std::vector<Row>& rows, Report& r) {
  double worst_speed = HUGE_VAL, worst_cpu = HUGE_VAL, worst_err = 0;
  for (const Row& row : rows)
    if (!row.gonio.empty() && row.gonio[0].ran && row.scipy.ran) {
      worst_speed = std::min(worst_speed, row.scipy.wall_s / row.gonio[0].wall_s);
      worst_cpu = std::min(worst_cpu, row.scipy.cpu_s / row.gonio[0].cpu_s);
      worst_err = std::max(worst_err, row.gonio[0].err.log_rmse / row.scipy.err.log_rmse);
    }
  r.line(fmt::format(
      "- Binary data file (the fit alone), default gonio settings, smallest over every "
      "material and size: {:.1f}x in wall time, {:.1f}x in CPU time; largest ratio of held-out "
      "log-RMSE gonio / scipy: {:.4f}.",
      worst_speed, worst_cpu, worst_err));
  for (const Row& row : rows)
    if (row.material.model == "lambert+ggx" && row.n >= 1000000 && !row.gonio.empty() &&
        row.gonio[0].ran)
      r.line(fmt::format(
          "- Lambert + GGX at n = {}: {:.2f} s whole process, {:.2f} s in the fit (goal: "
          "< 5 s).",
          fmt_n(row.n), row.gonio[0].wall_s, row.gonio[0].fit_s));
}

// The sample-file rows' goal line, the issue's: 5x scipy's wall time at <= 1.01x its error on
// every row, and the rows that miss it.
void csv_goal(const std::vector<CsvRow>& rows, Report& r) {
  double worst_speed = HUGE_VAL, worst_err = 0;
  std::vector<std::string> missed;
  for (const CsvRow& row : rows) {
    if (!row.gonio.ran || !row.scipy.ran) continue;
    worst_speed = std::min(worst_speed, ratio(row.scipy.wall_s, row.gonio.wall_s));
    worst_err = std::max(worst_err, ratio(row.gonio.err.log_rmse, row.scipy.err.log_rmse));
    if (!csv_goal_met(row))
      missed.push_back(fmt::format("{} at {} ({:.1f}x, error {:.4f})", row.material.label,
                                   fmt_n(row.n), ratio(row.scipy.wall_s, row.gonio.wall_s),
                                   ratio(row.gonio.err.log_rmse, row.scipy.err.log_rmse)));
  }
  r.line(fmt::format(
      "- CSV sample file, gonio-fit against the script, whole process: smallest speed-up {:.1f}x "
      "in wall time, largest error ratio {:.4f} (goal: 5x at <= 1.01 on every row); rows that "
      "miss it: {}.",
      worst_speed, worst_err,
      missed.empty() ? "none" : fmt::format("{}", fmt::join(missed, "; "))));
}

// Section 3: the goals, from the main tables' rows and the hard materials' result.
void goals_section(const FitBenchConfig& c, const MainTable& t,
                   const std::vector<std::string>& scipy_only, Report& r) {
  r.line("");
  r.line("## Goals");
  r.line("");
  if (c.binary) binary_goal(t.rows, r);
  if (c.csv) csv_goal(t.csv, r);
  for (const AutoRow& row : t.autos)
    if (row.chosen.ran)
      r.line(fmt::format("- --model auto, {} at n = {}: {:.2f} s, chose {} (goal: < 5 s).",
                         row.material.label, fmt_n(row.n), row.chosen.wall_s, row.chosen.model));
  if (c.hard)
    r.line(
        fmt::format("- Hard materials fitted by scipy and not by gonio: {}.",
                    scipy_only.empty() ? "none" : fmt::format("{}", fmt::join(scipy_only, ", "))));
}

int run(const FitBenchConfig& c) {
  const auto t_start = Clock::now();
  std::error_code ec;
  std::filesystem::create_directories(c.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "%s: cannot create: %s\n", c.out_dir.c_str(), ec.message().c_str());
    return 1;
  }
  Report r;
  r.line(fmt::format("# gonio-bench-fit, {}", today()));
  r.line("");
  r.line(fmt::format("Machine: {}; load average at the start {} (1, 5, 15 min).",
                     machine_description(), load_average()));
  r.line(fmt::format(
      "Sizes: {}; {} held-out directions per material; noise 1 % log-normal.",
      [&] {
        std::string s;
        for (std::size_t n : c.sizes)
          s += (s.empty() ? "" : ", ") + fmt_n(n);
        return s;
      }(),
      c.held_out));
  r.line("");

  const std::string data_path = (std::filesystem::path(c.out_dir) / "data.bin").string();
  auto table = main_section(c, data_path, r);
  if (!table) {
    std::fprintf(stderr, "%s\n", table.error().message.c_str());
    return 1;
  }
  if (c.csv) csv_section(*table, r);
  if (!c.auto_materials.empty()) {
    if (auto a = auto_section(c, data_path, *table, r); !a) {
      std::fprintf(stderr, "%s\n", a.error().message.c_str());
      return 1;
    }
  }
  std::vector<std::string> scipy_only;
  if (c.hard) {
    auto hard = hard_section(c, data_path, r);
    if (!hard) {
      std::fprintf(stderr, "%s\n", hard.error().message.c_str());
      return 1;
    }
    scipy_only = std::move(*hard);
  }
  if (c.scipy) goals_section(c, *table, scipy_only, r);
  r.line("");
  r.line(fmt::format("Benchmark wall time: {:.0f} s; load average at the end {}.",
                     std::chrono::duration<double>(Clock::now() - t_start).count(),
                     load_average()));
  if (!c.keep_data) std::filesystem::remove(data_path, ec);
  std::ofstream((std::filesystem::path(c.out_dir) / "fit-bench.md").string()) << r.text();
  return table->failures == 0 ? 0 : 1;
}

int fit_one(const FitOneConfig& c) {
  const auto t0 = Clock::now();
  auto data = read_data_file(c.data, false);
  if (!data) {
    std::fprintf(stderr, "gonio-bench-fit: %s\n", data.error().message.c_str());
    return 1;
  }
  const auto t1 = Clock::now();
  auto model = brdf::make_model(c.model);
  if (!model) {
    std::fprintf(stderr, "gonio-bench-fit: %s\n", model.error().message.c_str());
    return 1;
  }
  auto s = brdf::fit(*model, data->fit, c.options);
  if (!s) {
    std::fprintf(stderr, "gonio-bench-fit: %s: %s\n", c.data.c_str(), s.error().message.c_str());
    return 1;
  }
  const auto t2 = Clock::now();
  std::ofstream out(c.result);
  out << "params";
  for (double v : s->params)
    out << fmt::format(" {:.17g}", v);
  out << "\n";
  out << "termination " << s->termination << "\n";
  out << "iterations " << s->iterations << "\n";
  out << "solver " << s->solver << "\n";
  out << fmt::format("final_cost {:.17g}\n", s->final_cost);
  out << fmt::format("t_read {:.6f}\n", std::chrono::duration<double>(t1 - t0).count());
  out << fmt::format("t_fit {:.6f}\n", std::chrono::duration<double>(t2 - t1).count());
  out.close();
  if (!out) {
    std::fprintf(stderr, "gonio-bench-fit: %s: cannot write\n", c.result.c_str());
    return 1;
  }
  return 0;
}

}  // namespace gonio::bench
