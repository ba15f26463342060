// The store's API: runs with their provenance round trip, a committed target comes back
// exactly (rows, frame files, pixels), one transaction per target (a failure at any stage
// leaves no row and, after reopening, no file), retries and refusals, verify().
#include "gonio/store/store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "gonio/calibration/pipeline.h"
#include "gonio/common/sha256.h"
#include "store_fixture.h"
#include "test_env.h"

namespace gonio::store {
namespace {

// The store's default reject mask is the pipeline's, less kPatchRelative: an uncalibrated
// run's samples are fitted in relative units, not left out.
static_assert(kDefaultRejectMask ==
              (calibration::kPatchRejectMask & ~std::uint16_t{calibration::kPatchRelative}));

using gonio::testing::read_file;
using gonio::testing::TempDir;
using ::testing::HasSubstr;
using testing::kCrop;
using testing::kExposures;
using testing::kImageRoi;
using testing::kSamplesPerTarget;
using testing::make_commit;
using testing::make_run_spec;
using testing::test_options;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override { reopen(test_options()); }
  void reopen(StoreOptions options) {
    store_ = tl::unexpected(Error{});
    store_ = Store::open(dir_.file("store.db"), std::move(options));
    ASSERT_TRUE(store_) << store_.error().message;
  }
  std::int64_t running_run(int targets) {
    auto run = store_->create_run(make_run_spec(targets));
    EXPECT_TRUE(run) << run.error().message;
    EXPECT_TRUE(store_->set_run_state(*run, RunState::kRunning));
    return *run;
  }
  // Files in a run's frames folder.
  std::size_t files_on_disk(std::int64_t run) {
    std::size_t n = 0;
    const std::string folder = store_->frames_dir() + fmt::format("/run-{:06}", run);
    if (!std::filesystem::exists(folder)) return 0;
    for (const auto& e : std::filesystem::directory_iterator(folder))
      n += e.is_regular_file();
    return n;
  }
  TempDir dir_;
  Result<Store> store_ = tl::unexpected(Error{});
};

TEST_F(StoreTest, ARunRoundTripsWithItsProvenanceAndCalibration) {
  ASSERT_TRUE(store_->add_calibration("cal-2024-05-01", R"({"instrument_constant": 1.25})"));
  ASSERT_TRUE(store_->add_calibration("cal-2024-05-01", R"({"instrument_constant": 1.25})"));
  EXPECT_FALSE(store_->add_calibration("cal-2024-05-01", R"({"instrument_constant": 2})"));
  RunSpec spec = make_run_spec(5);
  spec.calibration_id = "cal-2024-05-01";
  auto id = store_->create_run(spec);
  ASSERT_TRUE(id) << id.error().message;
  auto r = store_->run(*id);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, RunState::kCreated);
  EXPECT_EQ(r->plan, spec.plan);
  EXPECT_EQ(r->plan_sha256, sha256_hex(spec.plan));
  EXPECT_EQ(r->calibration_id, "cal-2024-05-01");
  EXPECT_EQ(r->uuid.size(), 36u);
  EXPECT_EQ(r->uuid[14], '4');  // version 4
  EXPECT_EQ(r->provenance.sample_id, "S-042");
  EXPECT_EQ(r->provenance.sample_description, "brushed aluminium, 50 mm");
  EXPECT_EQ(r->provenance.operator_name, "A. Tester");
  EXPECT_EQ(r->provenance.x_axis_orientation, "brushing direction along the notched edge");
  EXPECT_EQ(r->provenance.software_version, software_version());
  EXPECT_EQ(r->provenance.white_standard, "R(0°/45°) = 0.952 ± 0.0024 (k = 1), serial SRS-95-0417");
  ASSERT_EQ(r->provenance.devices.size(), 2u);
  EXPECT_EQ(r->provenance.devices[1].role, "axis light");
  EXPECT_EQ(r->provenance.devices[1].firmware, "7");
  EXPECT_EQ(r->software_version, "0.1.0");
  EXPECT_EQ(r->targets, 5);
  EXPECT_EQ(r->created_utc.size(), 24u);  // 2024-05-01T12:00:00.000Z
  EXPECT_EQ(r->created_utc.back(), 'Z');
  EXPECT_EQ(store_->run_by_uuid(r->uuid)->id, *id);
  auto ts = store_->targets(*id);
  ASSERT_TRUE(ts);
  ASSERT_EQ(ts->size(), 5u);
  EXPECT_EQ((*ts)[4].spec.theta_o_deg, 11.0);
  EXPECT_EQ((*ts)[4].spec.joints.detector_deg, -8.0);
  EXPECT_EQ((*ts)[4].state, TargetState::kPending);
  // An unknown calibration is refused.
  spec.calibration_id = "nope";
  auto bad = store_->create_run(spec);
  ASSERT_FALSE(bad);
  EXPECT_THAT(bad.error().message, HasSubstr("no calibration 'nope'"));
  EXPECT_EQ(store_->runs()->size(), 1u);
}

TEST_F(StoreTest, RunStatesFollowTheirTransitions) {
  auto id = store_->create_run(make_run_spec(1));
  ASSERT_TRUE(id);
  auto early = store_->commit_target(*id, make_commit(0).commit);
  ASSERT_FALSE(early);
  EXPECT_THAT(early.error().message, HasSubstr("the run is created"));
  EXPECT_FALSE(store_->set_run_state(*id, RunState::kPaused));
  ASSERT_TRUE(store_->set_run_state(*id, RunState::kRunning));
  EXPECT_FALSE(store_->run(*id)->started_utc.empty());
  ASSERT_TRUE(store_->set_run_state(*id, RunState::kPaused));
  EXPECT_FALSE(store_->commit_target(*id, make_commit(0).commit));
  ASSERT_TRUE(store_->set_run_state(*id, RunState::kRunning));
  auto unfinished = store_->set_run_state(*id, RunState::kFinished);
  ASSERT_FALSE(unfinished);
  EXPECT_THAT(unfinished.error().message, HasSubstr("cannot finish with 1 targets pending"));
  ASSERT_TRUE(store_->commit_target(*id, make_commit(0).commit));
  ASSERT_TRUE(store_->set_run_state(*id, RunState::kFinished));
  EXPECT_FALSE(store_->run(*id)->finished_utc.empty());
  EXPECT_FALSE(store_->set_run_state(*id, RunState::kRunning));
  auto events = store_->events(*id);
  ASSERT_TRUE(events);
  ASSERT_EQ(events->size(), 4u);
  EXPECT_EQ((*events)[0].message, "created -> running");
  EXPECT_EQ((*events)[3].message, "running -> finished");
}

TEST_F(StoreTest, ACommittedTargetComesBackExactly) {
  const auto run = running_run(3);
  const auto owned = make_commit(1);
  ASSERT_TRUE(store_->commit_target(run, owned.commit)) << "commit";
  EXPECT_EQ(*store_->first_uncommitted(run), 0);
  auto rows = store_->sample_rows(run, 1);
  ASSERT_TRUE(rows);
  EXPECT_EQ(*rows, owned.commit.samples);
  auto ts = store_->targets(run);
  EXPECT_EQ((*ts)[1].state, TargetState::kDone);
  EXPECT_EQ((*ts)[1].attempts, 1);
  EXPECT_EQ((*ts)[1].started_utc, "2024-05-01T12:00:00.000Z");
  EXPECT_FALSE((*ts)[1].committed_utc.empty());

  auto frames = store_->frames(run);
  ASSERT_TRUE(frames);
  ASSERT_EQ(frames->size(), static_cast<std::size_t>(kExposures));
  for (int e = 0; e < kExposures; ++e) {
    const FrameInfo& f = (*frames)[static_cast<std::size_t>(e)];
    EXPECT_EQ(f.target, 1);
    EXPECT_EQ(f.exposure_index, e);
    EXPECT_EQ(f.exposure_us, owned.commit.frames[static_cast<std::size_t>(e)].exposure_us);
    EXPECT_EQ(f.black_level, 64);
    EXPECT_EQ(f.monitor_a, 1.5e-6);
    EXPECT_EQ(f.roi, kCrop);
    EXPECT_EQ(f.utc, "2024-05-01T12:00:01.000Z");
    EXPECT_EQ(f.file, fmt::format("run-{:06}/t00001-a1-e{:02}.png", run, e));
    const std::string bytes = read_file(store_->frames_dir() + "/" + f.file);
    EXPECT_EQ(static_cast<std::int64_t>(bytes.size()), f.bytes);
    EXPECT_EQ(sha256_hex(bytes), f.sha256);
    // The file carries its format version, and holds exactly the cropped pixels.
    EXPECT_THAT(bytes, HasSubstr("gonio frame format_version=1 run=" + store_->run(run)->uuid +
                                 " target=1 attempt=1 exposure=" + std::to_string(e)));
    const cv::Mat png = cv::imread(store_->frames_dir() + "/" + f.file, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(png.type(), CV_16UC1);
    ASSERT_EQ(png.cols, kCrop.width);
    ASSERT_EQ(png.rows, kCrop.height);
    const auto& src = owned.pixels[static_cast<std::size_t>(e)];
    int wrong = 0;
    for (int y = 0; y < kCrop.height; ++y)
      for (int x = 0; x < kCrop.width; ++x)
        wrong += png.at<std::uint16_t>(y, x) !=
                 src[static_cast<std::size_t>((y + kCrop.y - kImageRoi.y) * kImageRoi.width + x +
                                              kCrop.x - kImageRoi.x)];
    EXPECT_EQ(wrong, 0) << f.file;
  }
  EXPECT_TRUE(store_->verify()->empty());
}

TEST_F(StoreTest, ASecondCommitOfATargetIsRefused) {
  const auto run = running_run(2);
  ASSERT_TRUE(store_->commit_target(run, make_commit(0).commit));
  auto again = store_->commit_target(run, make_commit(0).commit);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(again.error().message, HasSubstr("run 1 target 0: already committed"));
  EXPECT_EQ(store_->sample_rows(run, 0)->size(), static_cast<std::size_t>(kSamplesPerTarget));
  EXPECT_EQ(store_->frames(run)->size(), static_cast<std::size_t>(kExposures));
  EXPECT_FALSE(store_->mark_failed(run, 0, "late failure"));
  auto unknown = store_->commit_target(run, make_commit(7).commit);
  ASSERT_FALSE(unknown);
  EXPECT_THAT(unknown.error().message, HasSubstr("run 1 target 7: no such target"));
}

TEST_F(StoreTest, BadInputIsRefusedBeforeAnythingIsWritten) {
  const auto run = running_run(2);
  auto owned = make_commit(0);
  owned.commit.samples[4].brdf = std::nan("");
  auto r = store_->commit_target(run, owned.commit);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("run 1 target 0: sample 4: brdf = nan"));
  owned = make_commit(0);
  owned.commit.samples[2].sigma = -0.1;
  r = store_->commit_target(run, owned.commit);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("sample 2: sigma = -0.1"));
  owned = make_commit(0);
  owned.commit.frames[0].monitor_a = std::numeric_limits<double>::infinity();
  r = store_->commit_target(run, owned.commit);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("exposure 0: monitor_a = inf"));
  owned = make_commit(0);
  owned.commit.frames[1].crop = Roi{90, 60, 48, 40};
  r = store_->commit_target(run, owned.commit);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message,
              HasSubstr("exposure 1: crop 48x40 at (90, 60) is not inside the image 96x64 at "
                        "(100, 50)"));
  owned = make_commit(0);
  owned.commit.frames[0].pixels = owned.commit.frames[0].pixels.first(100);
  r = store_->commit_target(run, owned.commit);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("exposure 0: 100 pixels for a 96x64 image"));
  EXPECT_EQ(files_on_disk(run), 0u);
  EXPECT_EQ(store_->frames(run)->size(), 0u);
  EXPECT_EQ(*store_->first_uncommitted(run), 0);
}

// One transaction per target: whatever stage fails, the target has no row and is pending.
TEST_F(StoreTest, AFailureMidCommitLeavesNoRowAndNoFile) {
  for (CommitStage stage : {CommitStage::kFilesDurable, CommitStage::kRowsWritten}) {
    SCOPED_TRACE(static_cast<int>(stage));
    StoreOptions o = test_options();
    o.commit_hook = [stage](CommitStage at, int) -> Result<void> {
      if (at == stage) return make_error(ErrorCode::kIo, "injected disk failure");
      return {};
    };
    reopen(o);
    const auto run = running_run(2);
    auto r = store_->commit_target(run, make_commit(0).commit);
    ASSERT_FALSE(r);
    EXPECT_THAT(r.error().message, HasSubstr("injected disk failure"));
    EXPECT_EQ(store_->frames(run)->size(), 0u);
    EXPECT_EQ(store_->sample_rows(run, 0)->size(), 0u);
    EXPECT_EQ((*store_->targets(run))[0].attempts, 0);
    EXPECT_EQ(*store_->first_uncommitted(run), 0);
    EXPECT_EQ(files_on_disk(run), 0u);
    reopen(test_options());
    EXPECT_EQ(store_->frames(run)->size(), 0u);
    EXPECT_EQ(files_on_disk(run), 0u);
    // And the target commits normally afterwards.
    ASSERT_TRUE(store_->commit_target(run, make_commit(0).commit));
    EXPECT_EQ(store_->sample_rows(run, 0)->size(), static_cast<std::size_t>(kSamplesPerTarget));
    EXPECT_EQ(files_on_disk(run), static_cast<std::size_t>(kExposures));
  }
}

TEST_F(StoreTest, OpenRemovesWhatACrashLeft) {
  const auto run = running_run(2);
  ASSERT_TRUE(store_->commit_target(run, make_commit(0).commit));
  const std::string folder = store_->frames_dir() + fmt::format("/run-{:06}/", run);
  gonio::testing::write_file(folder + ".tmp-t00001-a1-e00.png", "half a file");
  gonio::testing::write_file(folder + "t00001-a1-e01.png", "renamed, never committed");
  reopen(test_options());
  EXPECT_EQ(store_->cleanup().temporary_files,
            std::vector<std::string>{fmt::format("run-{:06}/.tmp-t00001-a1-e00.png", run)});
  EXPECT_EQ(store_->cleanup().unreferenced_files,
            std::vector<std::string>{fmt::format("run-{:06}/t00001-a1-e01.png", run)});
  EXPECT_FALSE(std::filesystem::exists(folder + "t00001-a1-e01.png"));
  EXPECT_EQ(files_on_disk(run), static_cast<std::size_t>(kExposures));  // the committed ones
  EXPECT_TRUE(store_->verify()->empty());
  auto events = store_->events();
  ASSERT_TRUE(events);
  EXPECT_EQ(events->back().kind, "cleanup");
  EXPECT_EQ(events->back().message,
            "removed 1 temporary and 1 unreferenced frame files left by an interrupted commit");
}

TEST_F(StoreTest, VerifyNamesACorruptAndAMissingFrameFile) {
  const auto run = running_run(3);
  for (int t = 0; t < 3; ++t)
    ASSERT_TRUE(store_->commit_target(run, make_commit(t).commit));
  auto frames = *store_->frames(run);
  const std::string corrupt = frames[2].file, missing = frames[5].file;
  {
    std::string bytes = read_file(store_->frames_dir() + "/" + corrupt);
    bytes[bytes.size() / 2] ^= 0x01;
    gonio::testing::write_file(store_->frames_dir() + "/" + corrupt, bytes);
  }
  std::filesystem::remove(store_->frames_dir() + "/" + missing);
  auto problems = store_->verify(run);
  ASSERT_TRUE(problems);
  ASSERT_EQ(problems->size(), 2u);
  EXPECT_EQ((*problems)[0].file, corrupt);
  EXPECT_EQ((*problems)[0].target, 1);
  EXPECT_THAT((*problems)[0].what, HasSubstr("sha256 "));
  EXPECT_THAT((*problems)[0].what, HasSubstr(", expected " + frames[2].sha256));
  EXPECT_EQ((*problems)[1].file, missing);
  EXPECT_EQ((*problems)[1].target, 2);
  EXPECT_EQ((*problems)[1].what, "missing");
}

TEST_F(StoreTest, AFailedTargetIsRecordedAndCanBeRetried) {
  const auto run = running_run(3);
  ASSERT_TRUE(store_->commit_target(run, make_commit(0).commit));
  ASSERT_TRUE(store_->mark_failed(run, 1, "axis detector: following error"));
  EXPECT_EQ(*store_->first_uncommitted(run), 2);
  auto ts = *store_->targets(run);
  EXPECT_EQ(ts[1].state, TargetState::kFailed);
  EXPECT_EQ(ts[1].error, "axis detector: following error");
  EXPECT_EQ(ts[1].attempts, 1);
  EXPECT_EQ(store_->run(run)->failed, 1);
  ASSERT_TRUE(store_->commit_target(run, make_commit(1).commit));
  ts = *store_->targets(run);
  EXPECT_EQ(ts[1].state, TargetState::kDone);
  EXPECT_EQ(ts[1].attempts, 2);
  EXPECT_EQ(store_->frames(run, 1)->front().file, fmt::format("run-{:06}/t00001-a2-e00.png", run));
  auto events = *store_->events(run);
  EXPECT_EQ(events.back().kind, "target_failed");
  EXPECT_EQ(events.back().message, "attempt 1: axis detector: following error");
}

TEST_F(StoreTest, SamplesOfARunLeaveOutTheRejectedOnes) {
  const auto run = running_run(3);
  for (int t = 0; t < 3; ++t)
    ASSERT_TRUE(store_->commit_target(run, make_commit(t).commit));
  auto s = store_->samples(run);
  ASSERT_TRUE(s) << s.error().message;
  // Per target sample 3 is saturated (a reject bit); sample 5 has no signal (kept).
  EXPECT_EQ(s->rejected, 3u);
  ASSERT_EQ(s->set.size(), 3u * (kSamplesPerTarget - 1));
  EXPECT_EQ(s->set.samples[0].brdf, testing::make_sample(0, 0).brdf);
  EXPECT_EQ(s->set.samples[11].brdf, testing::make_sample(1, 0).brdf);
  ASSERT_EQ(s->set.extra_columns.size(), 8u);
  EXPECT_EQ(s->set.extra_columns[3], "flags");
  EXPECT_EQ(s->set.extra_values[4][3], "64");  // sample 5 of target 0, kept with its flag
  EXPECT_EQ(s->set.extra_values[11][0], "1");  // the target
  // And the set is a valid sample file.
  auto parsed = brdf::parse_samples(brdf::format_samples(s->set), "round trip");
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->size(), s->set.size());
  EXPECT_EQ(parsed->samples[7].theta_o_deg, s->set.samples[7].theta_o_deg);
  auto all = store_->samples(run, {.include_rejected = true});
  EXPECT_EQ(all->set.size(), 3u * kSamplesPerTarget);
  EXPECT_EQ(all->rejected, 0u);
}

}  // namespace
}  // namespace gonio::store
