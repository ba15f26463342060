// brdf/fit_result.h is the one writer of the fit result JSON: gonio-fit's output is exactly
// fit_result_json() of the same fit (with the fit's own time), byte for byte, for one
// model and for --model auto, so that the API's export (which calls it) is gonio-fit's.
#include "gonio/brdf/fit_result.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <regex>
#include <string>

#include "gonio/brdf/factory.h"
#include "gonio/brdf/sample_file.h"
#include "gonio/brdf/shading_frame.h"
#include "test_env.h"

namespace gonio::testing {
namespace {

using nlohmann::ordered_json;

class FitResult : public ::testing::Test {
 protected:
  void SetUp() override {
    auto model = brdf::make_model("lambert+ggx");
    ASSERT_TRUE(model);
    const double truth[] = {0.25, 0.6, 0.2};
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0, 1);
    std::normal_distribution<double> noise(0, 0.02);
    brdf::SampleSet set;
    set.has_brdf = true;
    for (int i = 0; i < 600; ++i) {
      brdf::Sample s;
      s.theta_i_deg = 80 * std::sqrt(u(rng));
      s.theta_o_deg = 80 * std::sqrt(u(rng));
      s.phi_o_deg = i % 2 ? 180 + 30 * (u(rng) - 0.5) : 360 * u(rng);
      s.brdf = model->eval(truth, brdf::direction_from_angles_deg(s.theta_i_deg, 0),
                           brdf::direction_from_angles_deg(s.theta_o_deg, s.phi_o_deg)) *
               std::exp(noise(rng));
      set.samples.push_back(s);
    }
    samples_ = dir_.file("samples.csv");
    ASSERT_TRUE(brdf::write_sample_file(samples_, set));
    auto read = brdf::read_sample_file(samples_);
    ASSERT_TRUE(read);
    auto data = brdf::make_fit_data(*read);
    ASSERT_TRUE(data);
    data_ = std::move(*data);
    options_.threads = 1;
  }

  // gonio-fit's result for `model` with one thread, and its time_s.
  std::string gonio_fit(const std::string& model, double* time_s) {
    const CommandResult r = run_command({program_path("gonio-fit"), samples_, "--model", model,
                                         "--threads", "1", "-o", dir_.file("fit.json")});
    EXPECT_EQ(r.exit_code, 0) << r.out;
    const std::string text = read_file(dir_.file("fit.json"));
    *time_s = ordered_json::parse(text).at("time_s").get<double>();
    return text;
  }

  TempDir dir_;
  std::string samples_;
  brdf::FitData data_;
  brdf::FitOptions options_;
};

TEST_F(FitResult, GonioFitWritesFitResultJsonByteForByte) {
  auto model = brdf::make_model("lambert+ggx");
  auto s = brdf::fit(*model, data_, options_);
  ASSERT_TRUE(s) << s.error().message;
  double time_s = 0;
  const std::string cli = gonio_fit("lambert+ggx", &time_s);
  s->time_s = time_s;
  ordered_json j = brdf::fit_result_json(*s);
  j["samples"] = samples_;
  EXPECT_EQ(cli, j.dump(2) + "\n");
  // The documented keys, in order.
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items())
    keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"model", "params", "stderr", "metrics", "time_s",
                                            "solver", "termination", "iterations", "final_cost",
                                            "loss", "samples"}));
  EXPECT_NEAR(j["params"]["ggx.alpha"].get<double>(), 0.2, 0.01);
}

// A sample file with sigma and the pipeline's sigma_sys: gonio-fit's result has the
// systematic and total standard errors after the statistical ones, as fit_result_json gives
// them, and the total is the quadrature sum.
TEST_F(FitResult, SamplesWithASystematicSigmaGetTotalStandardErrors) {
  auto read = brdf::read_sample_file(samples_);
  ASSERT_TRUE(read);
  brdf::SampleSet set = *read;
  set.has_sigma = true;
  set.extra_columns = {"sigma_sys"};
  set.extra_values.clear();
  for (brdf::Sample& x : set.samples) {
    x.sigma = 0.02 * x.brdf;
    set.extra_values.push_back({fmt::format("{}", 1e-3 * x.brdf)});
  }
  const std::string path = dir_.file("with-sys.csv");
  ASSERT_TRUE(brdf::write_sample_file(path, set));
  const CommandResult r = run_command({program_path("gonio-fit"), path, "--model", "lambert+ggx",
                                       "--threads", "1", "-o", dir_.file("sys.json")});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const ordered_json cli = ordered_json::parse(read_file(dir_.file("sys.json")));
  auto again = brdf::read_sample_file(path);
  ASSERT_TRUE(again && again->has_sigma_sys);
  auto data = brdf::make_fit_data(*again);
  ASSERT_TRUE(data);
  auto s = brdf::fit(*brdf::make_model("lambert+ggx"), *data, options_);
  ASSERT_TRUE(s) << s.error().message;
  s->time_s = cli.at("time_s").get<double>();
  ordered_json j = brdf::fit_result_json(*s);
  j["samples"] = path;
  EXPECT_EQ(cli.dump(2), j.dump(2));
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items())
    keys.push_back(k);
  ASSERT_GE(keys.size(), 6u);
  EXPECT_EQ(std::vector<std::string>(keys.begin(), keys.begin() + 6),
            (std::vector<std::string>{"model", "params", "stderr", "stderr_systematic",
                                      "stderr_total", "uncertainty"}));
  for (const auto& [name, v] : j["params"].items()) {
    const double stat = j["stderr"][name], sys = j["stderr_systematic"][name];
    EXPECT_DOUBLE_EQ(j["stderr_total"][name].get<double>(), std::hypot(stat, sys)) << name;
  }
  // The scale moves the amplitudes by about its relative σ, not the lobe's width.
  EXPECT_NEAR(j["stderr_systematic"]["ggx.ks"].get<double>(),
              1e-3 * j["params"]["ggx.ks"].get<double>(),
              2e-4 * j["params"]["ggx.ks"].get<double>());
  EXPECT_LT(j["stderr_systematic"]["ggx.alpha"].get<double>(),
            0.1 * j["stderr"]["ggx.alpha"].get<double>());
  EXPECT_NEAR(j["uncertainty"]["scale_sigma_rel"].get<double>(), 1e-3, 1e-9);
}

TEST_F(FitResult, AutoSelectionTooByteForByte) {
  brdf::SelectionOptions so;
  so.fit = options_;
  auto sel = brdf::select_model(data_, so);
  ASSERT_TRUE(sel) << sel.error().message;
  double time_s = 0;
  const std::string cli = gonio_fit("auto", &time_s);
  sel->fit.time_s = time_s;
  sel->time_s = ordered_json::parse(cli).at("selection").at("time_s").get<double>();
  // The reason's last line gives the selection's time too.
  // The reason's last line has the times of the selection's phases, which differ between two
  // runs: it must be the same without its numbers, and is then taken from gonio-fit's.
  const auto last_line = [](const std::string& r) {
    return r.substr(r.rfind('\n', r.size() - 2) + 1);
  };
  const auto without_numbers = [](const std::string& t) {
    return std::regex_replace(t, std::regex("[0-9.]+ s\\b"), "T s");
  };
  const std::string cli_reason =
      ordered_json::parse(cli).at("selection").at("reason").get<std::string>();
  EXPECT_EQ(without_numbers(last_line(cli_reason)), without_numbers(last_line(sel->reason)));
  sel->reason.resize(sel->reason.size() - last_line(sel->reason).size());
  sel->reason += last_line(cli_reason);
  ordered_json j = brdf::fit_result_json(*sel, &data_);
  j["samples"] = samples_;
  EXPECT_EQ(cli, j.dump(2) + "\n");
  EXPECT_EQ(j["selection"]["chosen"], j["model"]);
}

// A robust fit of many samples lists at most kListedOutliers of those it down-weighted, the
// lowest weights, in index order, and counts them all.
TEST_F(FitResult, OutlierListIsCutToTheLowestWeights) {
  brdf::Selection sel;
  sel.chosen = sel.fit.model = "lambert+ggx";
  sel.outliers.robust = true;
  const std::size_t n = 2 * brdf::kListedOutliers + 500;
  for (std::size_t i = 0; i < n; ++i) {
    sel.outliers.down_weighted.push_back(3 * i);
    // Weights in a scrambled order, all below ½, none equal.
    sel.outliers.weights.push_back(0.01 + 0.4 * static_cast<double>((i * 7919) % n) / n);
  }
  const ordered_json j = brdf::fit_result_json(sel, &data_)["selection"]["outliers"];
  EXPECT_EQ(j["down_weighted"], n);
  EXPECT_EQ(j["listed"], brdf::kListedOutliers);
  const ordered_json& list = j["samples"];
  ASSERT_EQ(list.size(), brdf::kListedOutliers);
  std::vector<double> sorted = sel.outliers.weights;
  std::sort(sorted.begin(), sorted.end());
  const double cut = sorted[brdf::kListedOutliers - 1];
  for (std::size_t k = 0; k < list.size(); ++k) {
    EXPECT_LE(list[k]["weight"].get<double>(), cut) << k;
    if (k > 0) {
      EXPECT_LT(list[k - 1]["index"].get<std::size_t>(), list[k]["index"]) << k;
    }
    const std::size_t index = list[k]["index"];
    EXPECT_EQ(list[k].contains("theta_i"), index < data_.size()) << k;
  }
  // Below the limit, every one is listed.
  sel.outliers.down_weighted.resize(10);
  sel.outliers.weights.resize(10);
  const ordered_json few = brdf::fit_result_json(sel, &data_)["selection"]["outliers"];
  EXPECT_EQ(few["listed"], 10);
  EXPECT_EQ(few["samples"].size(), 10u);
}

TEST(StoreSource, NamesTheRunAndItsUnits) {
  const ordered_json j = brdf::store_source_json({"s.db", 3, "u", "S-7", "", 10, 12, 5});
  EXPECT_EQ(j.dump(), R"({"file":"s.db","run":3,"units":"relative","uuid":"u","sample_id":"S-7",)"
                      R"("calibration_id":"","targets_committed":10,"targets":12,)"
                      R"("samples_left_out_rejected":5})");
  EXPECT_EQ(brdf::store_source_json({"s.db", 3, "u", "S-7", "cal", 10, 12, 5})["units"], "sr^-1");
}

}  // namespace
}  // namespace gonio::testing
