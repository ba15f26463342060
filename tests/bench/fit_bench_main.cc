// gonio-bench-fit: fit time against held-out error, gonio's fitter against scipy's
// least_squares on the identical data (fit_bench.h; bench/README.md says how to read it).
// With --fit-one it is the child that the benchmark times: one gonio fit of one data file.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>
#include <vector>

#include "fit_bench.h"

int main(int argc, char** argv) {
  gonio::bench::FitBenchConfig config;
  config.scipy_script = GONIO_BENCH_SCIPY_SCRIPT;
  config.gonio_fit = GONIO_BENCH_GONIO_FIT;
  std::error_code ec;
  config.self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (ec) config.self = argv[0];

  CLI::App app{
      "gonio-bench-fit: fit time against held-out error on synthetic data of known truth, "
      "gonio's Ceres fitter against scipy.optimize.least_squares (see bench/README.md)"};
  app.add_flag("--quick", config.quick, "a run of a few seconds: small sizes, few materials");
  app.add_option("--sizes", config.sizes, "fit sample counts")->capture_default_str();
  app.add_option("--out-dir", config.out_dir, "for the data file and fit-bench.md")
      ->capture_default_str();
  app.add_option("--gonio-fit", config.gonio_fit, "the gonio-fit program")->capture_default_str();
  app.add_option("--python", config.python, "the python with scipy")->capture_default_str();
  app.add_option("--scipy-script", config.scipy_script, "the baseline")->capture_default_str();
  app.add_flag("!--no-scipy", config.scipy, "gonio only");
  app.add_flag("!--no-hard", config.hard, "skip the hard materials");
  app.add_option("--hard-size", config.hard_size, "samples per hard material")
      ->capture_default_str();
  app.add_option("--held-out", config.held_out, "held-out directions per material")
      ->capture_default_str();
  app.add_flag("--keep-data", config.keep_data, "keep the last data file and its CSV copy");
  app.add_option("--materials", config.materials,
                 "only materials whose label or model contains one of these (e.g. blinn)");
  app.add_flag("!--defaults-only", config.all_settings,
               "only gonio's default settings, no variants at 10^5 and up");
  app.add_flag("!--no-binary", config.binary, "skip the binary-file rows (the fit alone)");
  app.add_flag("!--no-csv", config.csv, "skip the sample-file rows (gonio-fit on a CSV)");
  app.add_option("--csv-runs", config.csv_runs,
                 "runs of each side per sample-file row, in turn; the fastest of each is kept")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--auto-materials", config.auto_materials,
                 "materials (labels) for the --model auto table; 'none': no table")
      ->capture_default_str();
  app.add_option("--auto-size", config.auto_size, "samples for the --model auto table")
      ->capture_default_str();

  gonio::bench::FitOneConfig one;
  std::string loss = "log", solver = "auto";
  CLI::Option* fit_one = app.add_option("--fit-one", one.data, "(child) fit one data file");
  app.add_option("--model", one.model, "(child) model name")->needs(fit_one);
  app.add_option("--result", one.result, "(child) result file")->needs(fit_one);
  app.add_option("--loss", loss, "(child) log | relative | cosine")->needs(fit_one);
  app.add_option("--solver", solver, "(child) auto | qr | cholesky")
      ->needs(fit_one)
      ->check(CLI::IsMember({"auto", "qr", "cholesky"}));
  app.add_option("--threads", one.options.threads, "(child) 0: every core")->needs(fit_one);
  app.add_option("--refine", one.options.refine, "(child) starts refined")->needs(fit_one);
  app.add_option("--start-subsample", one.options.start_subsample, "(child) 0: off")
      ->needs(fit_one);
  bool no_covariance = false, jets = false, ceres_refinement = false;
  app.add_flag("--no-covariance", no_covariance, "(child) no standard errors")->needs(fit_one);
  app.add_flag("--jets", jets, "(child) Jets for every model, no hand-written Jacobian")
      ->needs(fit_one);
  app.add_flag("--ceres-refinement", ceres_refinement,
               "(child) Ceres, not the normal-equations LM, for the refinement on all samples")
      ->needs(fit_one);
  CLI11_PARSE(app, argc, argv);
  one.options.compute_covariance = !no_covariance;
  one.options.analytic_derivatives = !jets;
  one.options.normal_equations_refinement = !ceres_refinement;

  if (*fit_one) {
    auto l = gonio::brdf::parse_fit_loss(loss);
    if (!l) {
      std::fprintf(stderr, "gonio-bench-fit: %s\n", l.error().message.c_str());
      return 2;
    }
    one.options.loss = *l;
    one.options.linear_solver = solver == "qr" ? gonio::brdf::FitLinearSolver::kDenseQr
                                : solver == "cholesky"
                                    ? gonio::brdf::FitLinearSolver::kDenseNormalCholesky
                                    : gonio::brdf::FitLinearSolver::kAuto;
    return gonio::bench::fit_one(one);
  }
  if (config.quick && app.count("--sizes") == 0) config.sizes = {1000, 3000};
  if (config.quick && app.count("--held-out") == 0) config.held_out = 5000;
  if (config.quick && app.count("--auto-size") == 0) config.auto_size = 3000;
  if (config.quick && app.count("--auto-materials") == 0) config.auto_materials.resize(1);
  if (config.auto_materials == std::vector<std::string>{"none"}) config.auto_materials.clear();
  return gonio::bench::run(config);
}
