// gonio-fit as a program: a fit written as the result JSON of docs/reference.md §5.3, --model auto
// with its reasons, --eval back to a sample file, bad input refused with the rows, and the
// exports (MERL, Mitsuba 3, pbrt-v4) and plots after a fit or --from a result.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "gonio/brdf/sample_file.h"
#include "gonio/store/store.h"
#include "test_env.h"

namespace gonio::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

// Directions of a sweep: half around the mirror direction.
std::string directions_file(const TempDir& dir, int n) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 8);
  std::string text = "theta_i,phi_i,theta_o,phi_o,note\n";
  for (int i = 0; i < n;) {
    const double ti = 80 * std::sqrt(u(rng));
    double to, po;
    if (i % 2) {
      to = std::abs(ti + g(rng));
      po = 180 + g(rng);
    } else {
      to = 80 * std::sqrt(u(rng));
      po = 360 * u(rng);
    }
    if (to > 85) continue;
    text += std::to_string(ti) + ",0," + std::to_string(to) + "," + std::to_string(po) + ",r" +
            std::to_string(i) + "\n";
    ++i;
  }
  write_file(dir.file("directions.csv"), text);
  return dir.file("directions.csv");
}

// The fifth column of a sample file as gonio-fit writes it (theta_i,phi_i,theta_o,phi_o,brdf).
std::vector<double> brdf_column(const std::string& csv) {
  std::vector<double> out;
  std::size_t pos = 0;
  while (pos < csv.size()) {
    const std::size_t eol = csv.find('\n', pos);
    const std::string line = csv.substr(pos, eol - pos);
    pos = eol == std::string::npos ? csv.size() : eol + 1;
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    std::size_t at = 0;
    for (int c = 0; c < 4; ++c)
      at = line.find(',', at) + 1;
    out.push_back(std::stod(line.substr(at)));
  }
  return out;
}

CommandResult gonio_fit(std::vector<std::string> args) {
  args.insert(args.begin(), program_path("gonio-fit"));
  return run_command(args);
}

class GonioFit : public ::testing::Test {
 protected:
  void SetUp() override {
    write_file(dir_.file("truth.json"),
               R"({"model": "lambert+ggx",
                   "params": {"lambert.rho": 0.3, "ggx.ks": 0.5, "ggx.alpha": 0.15}})");
    const CommandResult r =
        gonio_fit({"--eval", dir_.file("truth.json"), directions_file(dir_, 1500)});
    ASSERT_EQ(r.exit_code, 0) << r.out;
    write_file(dir_.file("samples.csv"), r.out);
  }
  TempDir dir_;
};

TEST_F(GonioFit, EvalFillsTheBrdfColumnAndKeepsExtraColumns) {
  const std::string samples = read_file(dir_.file("samples.csv"));
  EXPECT_THAT(samples, HasSubstr("# gonio samples format_version=1\n"));
  EXPECT_THAT(samples, HasSubstr("theta_i,phi_i,theta_o,phi_o,brdf,note\n"));
  EXPECT_THAT(samples, HasSubstr(",r7\n"));
}

TEST_F(GonioFit, FitsAndWritesTheResultJson) {
  const CommandResult r = gonio_fit({dir_.file("samples.csv"), "--model", "lambert+ggx", "-o",
                                     dir_.file("fit.json"), "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("lambert+ggx: CONVERGENCE"));  // the report, on stderr
  const json j = json::parse(read_file(dir_.file("fit.json")));
  EXPECT_EQ(j["model"], "lambert+ggx");
  EXPECT_NEAR(j["params"]["lambert.rho"].get<double>(), 0.3, 1e-8);
  EXPECT_NEAR(j["params"]["ggx.ks"].get<double>(), 0.5, 1e-8);
  EXPECT_NEAR(j["params"]["ggx.alpha"].get<double>(), 0.15, 1e-8);
  EXPECT_TRUE(j["stderr"]["ggx.alpha"].is_number());
  EXPECT_EQ(j["metrics"]["n"], 1500);
  for (const char* k : {"rmse", "log_rmse", "max_rel_err", "bic"})
    EXPECT_TRUE(j["metrics"][k].is_number()) << k;
  EXPECT_TRUE(j["time_s"].is_number());
  EXPECT_EQ(j["termination"], "CONVERGENCE");
  // And the result evaluates back to the data.
  const CommandResult e = gonio_fit({"--eval", dir_.file("fit.json"), dir_.file("samples.csv")});
  ASSERT_EQ(e.exit_code, 0) << e.out;
  const std::vector<double> fitted = brdf_column(e.out),
                            measured = brdf_column(read_file(dir_.file("samples.csv")));
  ASSERT_EQ(fitted.size(), 1500u);
  ASSERT_EQ(fitted.size(), measured.size());
  for (std::size_t i = 0; i < fitted.size(); ++i)
    EXPECT_NEAR(fitted[i], measured[i], 1e-9 * measured[i]) << "row " << i;
}

TEST_F(GonioFit, AutoKeepsTheSimplestSupportedModelAndSaysWhy) {
  const CommandResult r = gonio_fit({dir_.file("samples.csv"), "--model", "auto"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto at = r.out.find('{');
  ASSERT_NE(at, std::string::npos) << r.out;
  const json j = json::parse(r.out.substr(at, r.out.rfind('}') - at + 1), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.out;
  EXPECT_EQ(j["model"], "lambert+ggx");
  EXPECT_EQ(j["selection"]["chosen"], "lambert+ggx");
  EXPECT_THAT(j["selection"]["reason"].get<std::string>(),
              HasSubstr("not grown: lambert+ggx_aniso "));
  EXPECT_GE(j["selection"]["candidates"].size(), 6u);
  EXPECT_TRUE(j["selection"]["runner_up"].is_object());
  EXPECT_GT(j["selection"]["fits"].get<int>(), 6);
  EXPECT_FALSE(j["selection"]["outliers"]["robust"].get<bool>());
}

// With 5 % of the rows made 6 × too high, auto fits robustly, and --outliers writes the rows
// it down-weighted as a sample file: the rows as read (the extra column kept), their index,
// line and weight; nearly all of them the rows made outliers.
TEST_F(GonioFit, AutoWritesTheSamplesItDownWeighted) {
  auto set = brdf::read_sample_file(dir_.file("samples.csv"));
  ASSERT_TRUE(set) << set.error().message;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 0.01);
  for (std::size_t i = 0; i < set->size(); ++i)
    set->samples[i].brdf *= std::exp(noise(rng)) * (i % 20 == 7 ? 6.0 : 1.0);
  ASSERT_TRUE(brdf::write_sample_file(dir_.file("dirty.csv"), *set));
  const CommandResult r =
      gonio_fit({dir_.file("dirty.csv"), "--model", "auto", "-o", dir_.file("fit.json"),
                 "--outliers", dir_.file("outliers.csv"), "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json j = json::parse(read_file(dir_.file("fit.json")))["selection"]["outliers"];
  ASSERT_TRUE(j["robust"].get<bool>()) << j.dump(2);
  auto out = brdf::read_sample_file(dir_.file("outliers.csv"));
  ASSERT_TRUE(out) << out.error().message;
  EXPECT_EQ(out->extra_columns,
            (std::vector<std::string>{"note", "index", "line", "robust_weight"}));
  ASSERT_EQ(out->size(), j["down_weighted"].get<std::size_t>());
  ASSERT_GE(out->size(), 70u);  // of the 75 made outliers
  std::size_t gross = 0;
  for (std::size_t k = 0; k < out->size(); ++k) {
    const std::size_t i = std::stoul(out->extra_values[k][1]);
    ASSERT_LT(i, set->size());
    gross += i % 20 == 7;
    EXPECT_EQ(out->extra_values[k][0], set->extra_values[i][0]) << k;
    EXPECT_EQ(std::stoul(out->extra_values[k][2]), set->samples[i].line) << k;
    EXPECT_LT(std::stod(out->extra_values[k][3]), 0.5) << k;
    EXPECT_EQ(out->samples[k].brdf, set->samples[i].brdf) << k;
  }
  EXPECT_GE(gross, out->size() * 95 / 100);
  // A file with a column of one of those names keeps it; the new one is renamed.
  set->extra_columns = {"line"};
  ASSERT_TRUE(brdf::write_sample_file(dir_.file("named.csv"), *set));
  const CommandResult named = gonio_fit({dir_.file("named.csv"), "--model", "auto", "--outliers",
                                         dir_.file("o3.csv"), "--threads", "2"});
  ASSERT_EQ(named.exit_code, 0) << named.out;
  auto o3 = brdf::read_sample_file(dir_.file("o3.csv"));
  ASSERT_TRUE(o3) << o3.error().message;
  EXPECT_EQ(o3->extra_columns,
            (std::vector<std::string>{"line", "index", "fit_line", "robust_weight"}));
  EXPECT_EQ(o3->size(), out->size());
  const CommandResult fixed = gonio_fit(
      {dir_.file("dirty.csv"), "--model", "lambert+ggx", "--outliers", dir_.file("o2.csv")});
  EXPECT_EQ(fixed.exit_code, 2);
  EXPECT_THAT(fixed.out, HasSubstr("--outliers"));
  EXPECT_THAT(fixed.out, HasSubstr("only with --model auto"));
  const CommandResult eval = gonio_fit(
      {"--eval", dir_.file("fit.json"), dir_.file("dirty.csv"), "--outliers", dir_.file("o4.csv")});
  EXPECT_EQ(eval.exit_code, 2);
  EXPECT_THAT(eval.out, HasSubstr("not with --from or --eval"));
}

TEST_F(GonioFit, BadInputIsRefusedWithTheRows) {
  std::string text = read_file(dir_.file("samples.csv"));
  text += "10,0,20,180,nan,x\n95,0,20,180,0.1,y\n";
  write_file(dir_.file("bad.csv"), text);
  CommandResult r = gonio_fit({dir_.file("bad.csv"), "--model", "lambert+ggx"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("bad.csv: 2 bad rows"));
  EXPECT_THAT(r.out, HasSubstr("brdf = nan: not a finite number"));
  EXPECT_THAT(r.out, HasSubstr("theta_i = 95: must be in [0, 90]"));
  r = gonio_fit({dir_.file("samples.csv"), "--model", "lambert+gxx"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.out, HasSubstr("gxx"));
  r = gonio_fit({dir_.file("samples.csv"), "--model", "ggx", "--loss", "square"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.out, HasSubstr("loss 'square': unknown (known: log, relative, cosine)"));
  write_file(dir_.file("two.csv"), "theta_i,phi_i,theta_o,phi_o,brdf\n0,0,10,180,0.1\n");
  r = gonio_fit({dir_.file("two.csv"), "--model", "lambert+ggx"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("1 samples for a model with 3 parameters"));
  write_file(dir_.file("broken.json"),
             R"({"model": "lambert+ggx", "params": {"lambert.rho": 0.3}})");
  r = gonio_fit({"--eval", dir_.file("broken.json"), dir_.file("samples.csv")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("params.ggx.ks: missing or not a number"));
}

TEST_F(GonioFit, FitThenExportsAndPlots) {
  const CommandResult r = gonio_fit(
      {dir_.file("samples.csv"), "--model", "lambert+ggx", "-o", dir_.file("fit.json"), "--threads",
       "2", "--export-merl", dir_.file("fit.binary"), "--export-mitsuba", dir_.file("fit.xml"),
       "--export-pbrt", dir_.file("fit.pbrt"), "--plot", dir_.file("plots")});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(std::filesystem::file_size(dir_.file("fit.binary")), 34992012u);
  const std::string xml = read_file(dir_.file("fit.xml"));
  EXPECT_THAT(xml, HasSubstr("<bsdf type=\"blendbsdf\" id=\"gonio_fit\">"));
  EXPECT_THAT(xml, HasSubstr("<float name=\"weight\" value=\"0.5"));  // ggx.ks
  EXPECT_THAT(xml, HasSubstr("<float name=\"alpha\" value=\"0.15"));
  const std::string pbrt = read_file(dir_.file("fit.pbrt"));
  EXPECT_THAT(pbrt, HasSubstr("\"float roughness\" [ 0.15"));
  EXPECT_THAT(pbrt, HasSubstr("\"bool remaproughness\" false"));
  // The approximations of the pbrt mapping are said on stderr too.
  EXPECT_THAT(r.out, HasSubstr("fit.pbrt: approximate: pbrt-v4 uses the height-correlated"));
  for (const char* png : {"plots/slices.png", "plots/spheres.png"}) {
    const std::string bytes = read_file(dir_.file(png));
    ASSERT_GT(bytes.size(), 1000u) << png;
    EXPECT_EQ(bytes.substr(1, 3), "PNG") << png;
  }
}

TEST_F(GonioFit, ExportsFromAnExistingResult) {
  const CommandResult r =
      gonio_fit({"--from", dir_.file("truth.json"), "--export-mitsuba", dir_.file("t.xml"),
                 "--plot", dir_.file("p"), dir_.file("samples.csv")});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_THAT(read_file(dir_.file("t.xml")), HasSubstr("<float name=\"alpha\" value=\"0.15\"/>"));
  EXPECT_TRUE(std::filesystem::exists(dir_.file("p/spheres.png")));
  // --plot with --from and neither SAMPLES.csv nor a "samples" entry in the result.
  const CommandResult n = gonio_fit({"--from", dir_.file("truth.json"), "--plot", dir_.file("q")});
  EXPECT_EQ(n.exit_code, 2);
  EXPECT_THAT(n.out, HasSubstr("--plot with --from: give SAMPLES.csv"));
  const CommandResult none = gonio_fit({"--from", dir_.file("truth.json")});
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_THAT(none.out, HasSubstr("--from needs --export-merl"));
}

TEST_F(GonioFit, RefusedExportsExitNonZeroWithOneLine) {
  write_file(dir_.file("aniso.json"),
             R"({"model": "lambert+ggx_aniso",
                 "params": {"lambert.rho": 0.2, "ggx_aniso.ks": 0.5, "ggx_aniso.alpha_x": 0.1,
                            "ggx_aniso.alpha_y": 0.3, "ggx_aniso.aniso_angle_deg": 0}})");
  CommandResult r =
      gonio_fit({"--from", dir_.file("aniso.json"), "--export-merl", dir_.file("a.binary")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("--export-merl"));
  EXPECT_THAT(r.out, HasSubstr("anisotropic"));
  EXPECT_THAT(r.out, HasSubstr("a MERL table is isotropic (it has no phi_h axis)"));
  EXPECT_FALSE(std::filesystem::exists(dir_.file("a.binary")));
  write_file(dir_.file("ward.json"),
             R"({"model": "ward", "params": {"ward.ks": 0.5, "ward.alpha": 0.2}})");
  r = gonio_fit({"--from", dir_.file("ward.json"), "--export-pbrt", dir_.file("w.pbrt")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("component 'ward' has no counterpart in pbrt-v4"));
  r = gonio_fit({"--from", dir_.file("ward.json"), "--model", "ggx", "--export-pbrt", "x"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.out, HasSubstr("--from and --model exclude each other"));
}

// A run in goniod's store, written with the store's API: the fixture's 1500 samples over 15
// targets, every 10th flagged saturated and its value spoiled, so that a fit that used them
// would not find the truth.
TEST_F(GonioFit, FitsARunFromTheStoreWithoutTheRejectedSamples) {
  auto csv = brdf::read_sample_file(dir_.file("samples.csv"));
  ASSERT_TRUE(csv) << csv.error().message;
  const std::string db = dir_.file("goniod.db");
  std::string uuid;
  {
    store::StoreOptions o;
    o.reserve_bytes = 0;
    o.retention = store::Retention::kNone;
    auto s = store::Store::open(db, o);
    ASSERT_TRUE(s) << s.error().message;
    store::RunSpec spec;
    spec.plan = "test";
    spec.provenance.sample_id = "S-7";
    spec.targets.resize(15);
    auto run = s->create_run(spec);
    ASSERT_TRUE(run);
    ASSERT_TRUE(s->set_run_state(*run, store::RunState::kRunning));
    for (int t = 0; t < 15; ++t) {
      store::TargetCommit c;
      c.target = t;
      for (int k = 0; k < 100; ++k) {
        const brdf::Sample& in = csv->samples[static_cast<std::size_t>(100 * t + k)];
        brdf::MeasuredSample r;
        r.theta_i_deg = in.theta_i_deg;
        r.phi_i_deg = in.phi_i_deg;
        r.theta_o_deg = in.theta_o_deg;
        r.phi_o_deg = in.phi_o_deg;
        r.brdf = in.brdf;
        r.sigma = 0.01 * in.brdf;
        r.pixels = 64;
        if (k % 10 == 0) {
          r.flags = 1;  // saturated: a reject bit of the default mask
          r.brdf *= 5;
        } else if (k % 10 == 1) {
          r.flags = 1 << 6;  // below the noise floor: kept
        }
        c.samples.push_back(r);
      }
      ASSERT_TRUE(s->commit_target(*run, c));
    }
    uuid = s->run(*run)->uuid;
  }
  const CommandResult r = gonio_fit({"--store", db, "--run", "1", "--model", "lambert+ggx", "-o",
                                     dir_.file("fit.json"), "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("goniod.db run 1 (" + uuid +
                               ", sample S-7, running): 15 of 15 "
                               "targets committed; 1350 samples, 150 left out for reject flags "
                               "(mask 0x011b)"));
  const json j = json::parse(read_file(dir_.file("fit.json")));
  EXPECT_EQ(j["metrics"]["n"], 1350);
  EXPECT_NEAR(j["params"]["lambert.rho"].get<double>(), 0.3, 1e-8);
  EXPECT_NEAR(j["params"]["ggx.ks"].get<double>(), 0.5, 1e-8);
  EXPECT_NEAR(j["params"]["ggx.alpha"].get<double>(), 0.15, 1e-8);
  EXPECT_EQ(j["store"]["file"], db);
  EXPECT_EQ(j["store"]["run"], 1);
  EXPECT_EQ(j["store"]["uuid"], uuid);
  EXPECT_EQ(j["store"]["samples_left_out_rejected"], 150);
  // The run names no calibration: its values are relative, and gonio-fit says so.
  EXPECT_EQ(j["store"]["units"], "relative");
  EXPECT_THAT(r.out, HasSubstr("run 1 is uncalibrated"));
  EXPECT_FALSE(j.contains("samples"));
  // The run by its uuid gives the same fit.
  const CommandResult by_uuid = gonio_fit({"--store", db, "--run", uuid, "--model", "lambert"});
  ASSERT_EQ(by_uuid.exit_code, 0) << by_uuid.out;
  EXPECT_THAT(by_uuid.out, HasSubstr("1350 samples, 150 left out"));
  // Refusals.
  CommandResult bad = gonio_fit({"--store", db, "--run", "9", "--model", "lambert"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.out, HasSubstr("goniod.db: no run 9"));
  bad = gonio_fit({"--store", db, "--run", "99999999999999999999", "--model", "lambert"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.out, HasSubstr("goniod.db: no run 99999999999999999999"));
  bad = gonio_fit({"--store", db, "--model", "lambert"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.out, HasSubstr("--store needs --run ID"));
  bad = gonio_fit({"--run", "1", dir_.file("samples.csv"), "--model", "lambert"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.out, HasSubstr("--run needs --store FILE"));
  bad = gonio_fit({"--store", dir_.file("samples.csv"), "--run", "1", "--model", "lambert"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.out, HasSubstr("samples.csv: not a gonio store"));
}

}  // namespace
}  // namespace gonio::testing
