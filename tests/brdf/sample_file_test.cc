// The sample file format of docs/reference.md §5.1 and §5.2: what is accepted, what is refused
// (with the offending rows), and that a write/read round trip keeps every value and extra column.
#include "gonio/brdf/sample_file.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <thread>

#include "gonio/brdf/fit_data.h"
#include "test_env.h"

namespace gonio::brdf {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(SampleFile, ReadsColumnsInAnyOrderWithCommentsAndExtras) {
  auto set = parse_samples(R"(# gonio samples format_version=1
# measured on ref4, 2026-12-13
brdf,theta_o,phi_o,note,theta_i,phi_i,sigma
0.159,30,180,first,0,0,0.001

0.2,45.5,90,"with, comma",10,-20,0.002
)",
                           "inline.csv");
  ASSERT_TRUE(set) << set.error().message;
  ASSERT_EQ(set->size(), 2u);
  EXPECT_TRUE(set->has_brdf);
  EXPECT_TRUE(set->has_sigma);
  EXPECT_FALSE(set->has_weight);
  const Sample& s = set->samples[1];
  EXPECT_EQ(s.theta_i_deg, 10);
  EXPECT_EQ(s.phi_i_deg, -20);
  EXPECT_EQ(s.theta_o_deg, 45.5);
  EXPECT_EQ(s.phi_o_deg, 90);
  EXPECT_EQ(s.brdf, 0.2);
  EXPECT_EQ(s.sigma, 0.002);
  EXPECT_EQ(s.weight, 1);
  EXPECT_EQ(s.line, 6u);
  ASSERT_EQ(set->extra_columns, std::vector<std::string>{"note"});
  EXPECT_EQ(set->extra_values[1][0], "with, comma");
}

TEST(SampleFile, VersionLineIsOptionalButAnotherVersionIsRefused) {
  EXPECT_TRUE(parse_samples("theta_i,phi_i,theta_o,phi_o,brdf\n0,0,0,0,1\n", "a.csv"));
  auto bad = parse_samples("# gonio samples format_version=2\ntheta_i,phi_i,theta_o,phi_o,brdf\n",
                           "b.csv");
  ASSERT_FALSE(bad);
  EXPECT_THAT(bad.error().message, HasSubstr("b.csv: line 1"));
  EXPECT_THAT(bad.error().message, HasSubstr("format_version=1 only"));
}

TEST(SampleFile, MissingColumnsAreNamed) {
  auto r = parse_samples("theta_i,phi_i,theta_o,brdf\n", "m.csv");
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("m.csv: line 1: the header has no 'phi_o' column"));
  r = parse_samples("theta_i,phi_i,theta_o,phi_o\n1,2,3,4\n", "n.csv");
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("no 'brdf' column"));
  // A file of directions for --eval needs none.
  SampleReadOptions directions;
  directions.require_brdf = false;
  r = parse_samples("theta_i,phi_i,theta_o,phi_o\n1,2,3,4\n", "n.csv", directions);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_FALSE(r->has_brdf);
  r = parse_samples("# only comments\n", "e.csv");
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("e.csv: no header row"));
  r = parse_samples("theta_i,phi_i,theta_o,phi_o,brdf,brdf\n", "d.csv");
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("column 'brdf' appears twice"));
}

TEST(SampleFile, BadRowsAreAllListedByLineAndNothingIsDropped) {
  auto r = parse_samples(R"(theta_i,phi_i,theta_o,phi_o,brdf,sigma,weight
0,0,30,180,0.1,0.01,1
95,0,30,180,0.1,0.01,1
0,0,30,180,nan,0.01,1
0,0,30,180,-0.5,0.01,1
0,0,30,180,0.1,0,1
0,0,30,180,0.1,0.01,inf
0,0,30,180,abc,0.01,1
0,0,30,180,0.1
0,0,89.5,180,0.1,0.01,1
)",
                         "bad.csv");
  ASSERT_FALSE(r);
  const std::string& m = r.error().message;
  EXPECT_THAT(m, HasSubstr("bad.csv: 7 bad rows"));
  EXPECT_THAT(m, HasSubstr("line 3: theta_i = 95: must be in [0, 90]"));
  EXPECT_THAT(m, HasSubstr("line 4: brdf = nan: not a finite number"));
  EXPECT_THAT(m, HasSubstr("line 5: brdf = -0.5: must be in [0, inf]"));
  EXPECT_THAT(m, HasSubstr("line 6: sigma = 0: must be in (0, inf]"));
  EXPECT_THAT(m, HasSubstr("line 7: weight = inf: not a finite number"));
  EXPECT_THAT(m, HasSubstr("line 8: brdf = \"abc\": not a number"));
  EXPECT_THAT(m, HasSubstr("line 9: 5 fields, the header has 7"));
  EXPECT_THAT(m, Not(HasSubstr("line 2:")));
  EXPECT_THAT(m, Not(HasSubstr("line 10:")));
}

TEST(SampleFile, LongListsAreCut) {
  std::string text = "theta_i,phi_i,theta_o,phi_o,brdf\n";
  for (int i = 0; i < 50; ++i)
    text += "0,0,0,0,-1\n";
  SampleReadOptions o;
  o.max_listed_errors = 3;
  auto r = parse_samples(text, "many.csv", o);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("50 bad rows"));
  EXPECT_THAT(r.error().message, HasSubstr("and 47 more"));
}

TEST(SampleFile, WriteThenReadKeepsEveryValue) {
  SampleSet set;
  set.has_brdf = set.has_sigma = set.has_channel = set.has_weight = true;
  set.extra_columns = {"exposure_us", "comment"};
  for (int i = 0; i < 100; ++i) {
    Sample s;
    s.theta_i_deg = 0.1 * i * (1 + 1e-13);
    s.phi_i_deg = -3.3 * i;
    s.theta_o_deg = 89.5 - 0.37 * i;
    s.phi_o_deg = 180 + 1.0 / 3.0;
    s.brdf = std::exp(-0.2 * i) / M_PI;
    s.sigma = 1e-5 * (i + 1);
    s.channel = i % 2 ? "550nm" : "R,G";
    s.weight = 0.5 + i;
    set.samples.push_back(s);
    set.extra_values.push_back({std::to_string(1000 + i), "say \"hi\""});
  }
  testing::TempDir dir;
  const std::string path = dir.file("out.csv");
  ASSERT_TRUE(write_sample_file(path, set));
  EXPECT_THAT(testing::read_file(path), HasSubstr("# gonio samples format_version=1\n"));
  auto back = read_sample_file(path);
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->size(), set.size());
  for (std::size_t i = 0; i < set.size(); ++i) {
    const Sample& a = set.samples[i];
    const Sample& b = back->samples[i];
    EXPECT_EQ(a.theta_i_deg, b.theta_i_deg);
    EXPECT_EQ(a.phi_i_deg, b.phi_i_deg);
    EXPECT_EQ(a.theta_o_deg, b.theta_o_deg);
    EXPECT_EQ(a.phi_o_deg, b.phi_o_deg);
    EXPECT_EQ(a.brdf, b.brdf);
    EXPECT_EQ(a.sigma, b.sigma);
    EXPECT_EQ(a.weight, b.weight);
    EXPECT_EQ(a.channel, b.channel);
    EXPECT_EQ(set.extra_values[i], back->extra_values[i]);
  }
  EXPECT_EQ(back->extra_columns, set.extra_columns);
}

// Every value of two reads, for the comparisons of a parallel read with a serial one.
void expect_same_sets(const SampleSet& a, const SampleSet& b, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.has_brdf, b.has_brdf);
  EXPECT_EQ(a.has_sigma, b.has_sigma);
  EXPECT_EQ(a.has_weight, b.has_weight);
  EXPECT_EQ(a.has_channel, b.has_channel);
  EXPECT_EQ(a.has_sigma_sys, b.has_sigma_sys);
  EXPECT_EQ(a.extra_columns, b.extra_columns);
  EXPECT_EQ(a.extra_values, b.extra_values);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Sample& x = a.samples[i];
    const Sample& y = b.samples[i];
    EXPECT_EQ(x.theta_i_deg, y.theta_i_deg) << i;
    EXPECT_EQ(x.phi_i_deg, y.phi_i_deg) << i;
    EXPECT_EQ(x.theta_o_deg, y.theta_o_deg) << i;
    EXPECT_EQ(x.phi_o_deg, y.phi_o_deg) << i;
    EXPECT_EQ(x.brdf, y.brdf) << i;
    EXPECT_EQ(x.sigma, y.sigma) << i;
    EXPECT_EQ(x.weight, y.weight) << i;
    EXPECT_EQ(x.sigma_sys, y.sigma_sys) << i;
    EXPECT_EQ(x.channel, y.channel) << i;
    EXPECT_EQ(x.line, y.line) << i;
  }
}

SampleReadOptions on_threads(int threads, std::size_t min_chunk_bytes = 1) {
  SampleReadOptions o;
  o.threads = threads;
  o.min_chunk_bytes = min_chunk_bytes;
  return o;
}

constexpr std::string_view kMixedHeader =
    "# gonio samples format_version=1\nphi_o,theta_i,phi_i,theta_o,brdf,channel,sigma,weight,"
    "note\r\n";

// The fitter's arrays of two reads, compared exactly.
void expect_same_fit_data(const FitData& a, const FitData& b, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.size(), b.size());
  for (const FitData* d : {&a, &b}) {
    ASSERT_EQ(d->wi.size(), d->size());
    ASSERT_EQ(d->wo.size(), d->size());
  }
  EXPECT_EQ(a.f, b.f);
  EXPECT_EQ(a.sigma, b.sigma);
  EXPECT_EQ(a.weight, b.weight);
  EXPECT_EQ(a.sigma_sys, b.sigma_sys);
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (const auto& [u, v] : {std::pair{a.wi[i], b.wi[i]}, std::pair{a.wo[i], b.wo[i]}}) {
      EXPECT_EQ(u.x, v.x) << i;
      EXPECT_EQ(u.y, v.y) << i;
      EXPECT_EQ(u.z, v.z) << i;
    }
  }
}

// Rows of every kind the reader takes: plain and quoted fields, CRLF, blank and comment lines
// between the rows, spaces around values, extra columns (under kMixedHeader).
std::string mixed_rows(int rows) {
  std::string text;
  for (int i = 0; i < rows; ++i) {
    if (i % 7 == 3) text += "\n";
    if (i % 11 == 5) text += "# a comment, with \"quotes\"\n";
    if (i % 13 == 8) text += "   \t\r\n";
    const std::string v = std::to_string(0.37 * i);
    text += i % 5 == 0 ? "\"" + v + "\", " + v + " ,+1," : "-" + v + "," + v + ",1e0,";
    text += std::to_string(i % 90) + "," + std::to_string(0.01 * (i + 1)) + ",";
    text += i % 3 == 0 ? "\"R,G\"" : "550nm";
    text += "," + std::to_string(0.001 * (i + 1)) + ",0.5,";
    text += i % 4 == 0 ? "\"say \"\"hi\"\"\"" : "n" + std::to_string(i);
    text += i % 2 ? "\r\n" : "\n";
  }
  return text;
}

// The line number that a line appended to `text` gets.
std::size_t next_line(const std::string& text) {
  return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
}

// The data lines are cut into as many chunks as there are threads, at line starts: whatever
// the cuts, the rows, their order and their line numbers are those of a serial read.
TEST(SampleFile, ParallelReadGivesTheRowsOfASerialRead) {
  const std::string text = std::string(kMixedHeader) + mixed_rows(60);
  auto serial = parse_samples(text, "mixed.csv", on_threads(1));
  ASSERT_TRUE(serial) << serial.error().message;
  ASSERT_EQ(serial->size(), 60u);
  EXPECT_EQ(serial->samples[0].line, 3u);
  EXPECT_EQ(serial->extra_values[4][0], "say \"hi\"");
  EXPECT_EQ(serial->samples[3].channel, "R,G");
  for (int threads = 2; threads <= 24; ++threads) {
    auto parallel = parse_samples(text, "mixed.csv", on_threads(threads));
    ASSERT_TRUE(parallel) << parallel.error().message;
    expect_same_sets(*serial, *parallel, std::to_string(threads) + " threads");
  }
}

TEST(SampleFile, ParallelReadGivesTheErrorsOfASerialRead) {
  // Bad rows of each kind, spread over the file.
  std::string text = std::string(kMixedHeader) + mixed_rows(10);
  const std::size_t weight_line = next_line(text);
  text += "0,0,0,0,1,x,1,-2,n\n" + mixed_rows(30);
  const std::size_t nan_line = next_line(text);
  text += "0,0,0,0,nan,x,1,1,n\n0,0,0,0,1,x,1\n\n0,95,0,0,1,x,1,1,n\n";
  text += "0,0,0,0,-1,x,1,1,n\n0,0,0,0,abc,x,1,1,n\n# c\n0,0,0,0,1,x,0,1,n\n";
  SampleReadOptions serial_options = on_threads(1);
  serial_options.max_listed_errors = 4;
  auto serial = parse_samples(text, "bad.csv", serial_options);
  ASSERT_FALSE(serial);
  const std::string& m = serial.error().message;
  EXPECT_THAT(m,
              HasSubstr(fmt::format(
                  "bad.csv: 7 bad rows: line {}: weight = -2: must be in "
                  "[0, inf]; line {}: brdf = nan: not a finite number; "
                  "line {}: 7 fields, the header has 9; line {}: theta_i = 95: must be in [0, 90]",
                  weight_line, nan_line, nan_line + 1, nan_line + 3)));
  EXPECT_THAT(m, HasSubstr("; and 3 more"));
  for (int threads = 2; threads <= 24; ++threads) {
    SampleReadOptions o = on_threads(threads);
    o.max_listed_errors = 4;
    auto parallel = parse_samples(text, "bad.csv", o);
    ASSERT_FALSE(parallel);
    EXPECT_EQ(parallel.error().message, m) << threads << " threads";
  }
  // A line that stops the read (another format_version, a quote left open) is the error, after
  // bad rows or before them, in whatever chunk it is.
  for (const std::string stop : {"# gonio samples format_version=2", "0,0,0,0,\"1,x,1,1,n"}) {
    const std::string stopped = text + stop + "\n" + mixed_rows(5);
    auto one = parse_samples(stopped, "stop.csv", on_threads(1));
    ASSERT_FALSE(one);
    EXPECT_THAT(one.error().message,
                HasSubstr(fmt::format("stop.csv: line {}: ", next_line(text))));
    for (int threads = 2; threads <= 24; ++threads) {
      auto parallel = parse_samples(stopped, "stop.csv", on_threads(threads));
      ASSERT_FALSE(parallel);
      EXPECT_EQ(parallel.error().message, one.error().message) << threads << " threads";
    }
  }
}

TEST(SampleFile, LineLongerThanAChunk) {
  std::string text = "theta_i,phi_i,theta_o,phi_o,brdf,note\n";
  for (int i = 0; i < 20; ++i)
    text += "1,2,3,4,5,short\n";
  text += "1,2,3,4,5," + std::string(5000, 'x') + "\n";
  for (int i = 0; i < 20; ++i)
    text += "1,2,3,4,5,short\n";
  auto serial = parse_samples(text, "long.csv", on_threads(1));
  ASSERT_TRUE(serial) << serial.error().message;
  ASSERT_EQ(serial->size(), 41u);
  EXPECT_EQ(serial->extra_values[20][0].size(), 5000u);
  EXPECT_EQ(serial->samples[40].line, 42u);
  for (int threads : {2, 3, 8, 64}) {
    auto parallel = parse_samples(text, "long.csv", on_threads(threads, 64));
    ASSERT_TRUE(parallel) << parallel.error().message;
    expect_same_sets(*serial, *parallel, std::to_string(threads) + " threads");
  }
}

TEST(SampleFile, LastLineWithoutANewline) {
  for (int threads : {1, 2, 5}) {
    SCOPED_TRACE(threads);
    auto r = parse_samples("theta_i,phi_i,theta_o,phi_o,brdf\n0,0,0,0,1\n1,2,3,4,0.5", "end.csv",
                           on_threads(threads));
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->size(), 2u);
    EXPECT_EQ(r->samples[1].brdf, 0.5);
    EXPECT_EQ(r->samples[1].line, 3u);
    r = parse_samples("theta_i,phi_i,theta_o,phi_o,brdf\r\n0,0,0,0,1\r\n1,2,3,4,0.5\r", "crlf.csv",
                      on_threads(threads));
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->size(), 2u);
    EXPECT_EQ(r->samples[1].brdf, 0.5);
    r = parse_samples("theta_i,phi_i,theta_o,phi_o,brdf\n0,0,0,0,1\n1,2,3,4,-1", "bad_end.csv",
                      on_threads(threads));
    ASSERT_FALSE(r);
    EXPECT_THAT(r.error().message, HasSubstr("bad_end.csv: 1 bad row: line 3: brdf = -1"));
    r = parse_samples("theta_i,phi_i,theta_o,phi_o,brdf", "header.csv", on_threads(threads));
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(r->size(), 0u);
  }
}

// A number is what std::from_chars reads in full, after one optional '+' and the field's
// outer spaces: no hex, no digit separators, nothing left over; inf and nan are read and then
// refused as not finite. Quoted or not, a value reads the same.
TEST(SampleFile, NumbersAreReadAsTheyAlwaysWere) {
  struct Case {
    std::string field;
    double value;         // when accepted
    std::string refusal;  // empty: accepted
  };
  const std::vector<Case> cases = {
      {"+1", 1, ""},
      {" 2 ", 2, ""},
      {"\t3\r", 3, ""},
      {"1e1", 10, ""},
      {"1E-2", 0.01, ""},
      {".5", 0.5, ""},
      {"5.", 5, ""},
      {"0.1000000000000000055511151231257827", 0.1, ""},
      {"4.9e-324", 4.9e-324, ""},
      {"0x10", 0, "brdf = \"0x10\": not a number"},
      {"++1", 0, "brdf = \"++1\": not a number"},
      {"+", 0, "brdf = \"+\": not a number"},
      {"1e", 0, "brdf = \"1e\": not a number"},
      {"1_0", 0, "brdf = \"1_0\": not a number"},
      {"1 0", 0, "brdf = \"1 0\": not a number"},
      {"1e400", 0, "brdf = \"1e400\": not a number"},
      {"", 0, "brdf = \"\": not a number"},
      {"inf", 0, "brdf = inf: not a finite number"},
      {"+infinity", 0, "brdf = +infinity: not a finite number"},
      {"NaN", 0, "brdf = NaN: not a finite number"},
      {"-0.5", 0, "brdf = -0.5: must be in [0, inf]"},
  };
  for (const Case& c : cases) {
    const bool spaced = c.field.find_first_of(" \t\r") != std::string::npos;
    for (const std::string& field : {c.field, "\"" + c.field + "\""}) {
      if (spaced && field.front() == '"') continue;  // spaces inside quotes are kept
      SCOPED_TRACE(field);
      auto r = parse_samples("theta_i,phi_i,theta_o,phi_o,brdf\n0,0,0,0," + field + "\n", "n.csv");
      if (c.refusal.empty()) {
        ASSERT_TRUE(r) << r.error().message;
        EXPECT_EQ(r->samples[0].brdf, c.value);
      } else {
        ASSERT_FALSE(r);
        EXPECT_THAT(r.error().message, HasSubstr("line 2: " + c.refusal));
      }
    }
  }
}

// The i-th of a large set's samples: directions spread over the hemisphere, a smooth value.
Sample spread_sample(int i) {
  Sample s;
  s.theta_i_deg = std::fmod(0.0123456789 * i, 90);
  s.phi_i_deg = std::fmod(1.23456789 * i, 360) - 180;
  s.theta_o_deg = std::fmod(0.0987654321 * i, 90);
  s.phi_o_deg = std::fmod(9.87654321 * i, 360) - 180;
  s.brdf = std::exp(-1e-4 * i) / M_PI;
  return s;
}

// A file of a few megabytes is read in chunks with the default options.
TEST(SampleFile, LargeFileReadInParallelAsInSerial) {
  SampleSet set;
  set.has_brdf = set.has_sigma = true;
  set.extra_columns = {"pixels"};
  for (int i = 0; i < 30000; ++i) {
    Sample s = spread_sample(i);
    s.sigma = 1e-3 * s.brdf + 1e-9;
    set.samples.push_back(s);
    set.extra_values.push_back({std::to_string(i % 97)});
  }
  testing::TempDir dir;
  const std::string path = dir.file("large.csv");
  ASSERT_TRUE(write_sample_file(path, set));
  auto serial = read_sample_file(path, on_threads(1));
  ASSERT_TRUE(serial) << serial.error().message;
  auto parallel = read_sample_file(path);
  ASSERT_TRUE(parallel) << parallel.error().message;
  expect_same_sets(*serial, *parallel, "default options");
  ASSERT_EQ(parallel->size(), set.size());
  for (std::size_t i = 0; i < set.size(); ++i) {
    EXPECT_EQ(parallel->samples[i].theta_i_deg, set.samples[i].theta_i_deg);
    EXPECT_EQ(parallel->samples[i].brdf, set.samples[i].brdf);
    EXPECT_EQ(parallel->samples[i].line, i + 3);
  }
  // An empty file has no header.
  testing::write_file(dir.file("empty.csv"), "");
  auto empty = read_sample_file(dir.file("empty.csv"));
  ASSERT_FALSE(empty);
  EXPECT_THAT(empty.error().message, HasSubstr("empty.csv: no header row"));
}

// Asked to map (gonio-fit does), a regular file is mapped and anything else (here a FIFO, as
// a pipe into gonio-fit would be) is read into a buffer; by default every file is read. The
// same rows each way. A file without extra columns keeps no per-row list of them.
TEST(SampleFile, MappedReadAndFifoGiveTheRowsOfARead) {
  SampleSet set;
  set.has_brdf = true;
  for (int i = 0; i < 5000; ++i) {
    Sample s;
    s.theta_i_deg = std::fmod(0.0123456789 * i, 90);
    s.theta_o_deg = std::fmod(0.0987654321 * i, 90);
    s.phi_o_deg = std::fmod(9.87654321 * i, 360) - 180;
    s.brdf = std::exp(-1e-4 * i) / M_PI;
    set.samples.push_back(s);
  }
  testing::TempDir dir;
  const std::string path = dir.file("plain.csv");
  ASSERT_TRUE(write_sample_file(path, set));
  SampleReadOptions map;
  map.map_file = true;
  auto read = read_sample_file(path);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(read->size(), set.size());
  EXPECT_TRUE(read->extra_columns.empty());
  EXPECT_TRUE(read->extra_values.empty());
  for (std::size_t i = 0; i < set.size(); ++i)
    EXPECT_EQ(read->samples[i].brdf, set.samples[i].brdf) << i;
  auto mapped = read_sample_file(path, map);
  ASSERT_TRUE(mapped) << mapped.error().message;
  expect_same_sets(*read, *mapped, "mapped");
  const std::string fifo = dir.file("pipe.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0) << std::strerror(errno);
  const std::string text = testing::read_file(path);
  std::jthread writer([&] { testing::write_file(fifo, text); });
  auto piped = read_sample_file(fifo, map);
  writer.join();
  ASSERT_TRUE(piped) << piped.error().message;
  expect_same_sets(*read, *piped, "a FIFO");
  // The errors of a mapped read are a read's.
  testing::write_file(dir.file("bad.csv"), "theta_i,phi_i,theta_o,phi_o,brdf\n10,0,20,180,-1\n");
  auto bad = read_sample_file(dir.file("bad.csv"), map);
  ASSERT_FALSE(bad);
  EXPECT_THAT(bad.error().message, HasSubstr("bad.csv: 1 bad row: "));
  EXPECT_THAT(bad.error().message, HasSubstr("line 2: brdf = -1: must be in [0, inf]"));
}

// Read straight into the fitter's arrays, a file gives what make_fit_data gives of its rows,
// bit for bit, on any number of threads; and the same errors.
TEST(SampleFile, FitDataReadGivesTheArraysOfTheRows) {
  const std::string text = std::string(kMixedHeader) + mixed_rows(60);
  auto rows = parse_samples(text, "mixed.csv", on_threads(1));
  ASSERT_TRUE(rows) << rows.error().message;
  auto expected = make_fit_data(*rows);
  ASSERT_TRUE(expected) << expected.error().message;
  ASSERT_EQ(expected->size(), 60u);
  ASSERT_EQ(expected->sigma.size(), 60u);
  ASSERT_EQ(expected->weight.size(), 60u);
  EXPECT_NEAR(expected->wi[7].z, std::cos(2.59 * M_PI / 180), 1e-15);  // theta_i = 0.37 * 7
  for (int threads = 1; threads <= 24; ++threads) {
    auto direct = parse_fit_data(text, "mixed.csv", on_threads(threads));
    ASSERT_TRUE(direct) << direct.error().message;
    expect_same_fit_data(*expected, *direct, std::to_string(threads) + " threads");
  }
  // Without sigma and weight columns, their arrays stay empty, as make_fit_data leaves them.
  const std::string bare = "theta_i,phi_i,theta_o,phi_o,brdf\n10,0,20,180,0.5\n30,45,60,-135,2\n";
  auto bare_direct = parse_fit_data(bare, "bare.csv");
  ASSERT_TRUE(bare_direct) << bare_direct.error().message;
  EXPECT_TRUE(bare_direct->sigma.empty());
  EXPECT_TRUE(bare_direct->weight.empty());
  expect_same_fit_data(*make_fit_data(*parse_samples(bare, "bare.csv")), *bare_direct, "bare");
  // The errors: bad rows, a line that stops the read, a missing brdf column even when the
  // options say a brdf is not required (a fit needs it).
  std::string bad = std::string(kMixedHeader) + mixed_rows(20) + "0,0,0,0,nan,x,1,1,n\n";
  bad += mixed_rows(20) + "0,95,0,0,1,x,1,1,n\n0,0,0,0,\"1,x,1,1,n\n" + mixed_rows(3);
  for (int threads : {1, 2, 3, 7}) {
    auto a = parse_samples(bad, "bad.csv", on_threads(threads));
    auto b = parse_fit_data(bad, "bad.csv", on_threads(threads));
    ASSERT_FALSE(a);
    ASSERT_FALSE(b);
    EXPECT_EQ(a.error().message, b.error().message) << threads << " threads";
    const std::string many_bad = bad.substr(0, bad.rfind("0,0,0,0,\""));
    auto c = parse_samples(many_bad, "bad.csv", on_threads(threads));
    auto d = parse_fit_data(many_bad, "bad.csv", on_threads(threads));
    ASSERT_FALSE(c);
    ASSERT_FALSE(d);
    EXPECT_THAT(c.error().message, HasSubstr("2 bad rows"));
    EXPECT_EQ(c.error().message, d.error().message) << threads << " threads";
  }
  SampleReadOptions directions_only;
  directions_only.require_brdf = false;
  auto no_brdf =
      parse_fit_data("theta_i,phi_i,theta_o,phi_o\n1,2,3,4\n", "dirs.csv", directions_only);
  ASSERT_FALSE(no_brdf);
  EXPECT_THAT(no_brdf.error().message, HasSubstr("dirs.csv: line 1: the header has no 'brdf'"));
}

// The pipeline's sigma_sys column: an extra column kept as text, and a number ≥ 0 read into
// Sample::sigma_sys and FitData::sigma_sys by both readers; a bad value is a bad row.
TEST(SampleFile, TheSigmaSysColumnIsReadAsANumberAndKept) {
  const std::string text =
      "theta_i,phi_i,theta_o,phi_o,brdf,sigma,sigma_sys,pixels\n"
      "10,0,20,180,0.5,0.01,2.5e-05,256\n"
      "30,45,60,-135,2,0.02,0,12\n";
  auto set = parse_samples(text, "sys.csv");
  ASSERT_TRUE(set) << set.error().message;
  EXPECT_TRUE(set->has_sigma_sys);
  EXPECT_EQ(set->samples[0].sigma_sys, 2.5e-05);
  EXPECT_EQ(set->samples[1].sigma_sys, 0);
  EXPECT_EQ(set->extra_columns, (std::vector<std::string>{"sigma_sys", "pixels"}));
  EXPECT_EQ(set->extra_values[0][0], "2.5e-05");
  auto from_set = make_fit_data(*set);
  ASSERT_TRUE(from_set);
  EXPECT_EQ(from_set->sigma_sys, (std::vector<double>{2.5e-05, 0}));
  auto direct = parse_fit_data(text, "sys.csv");
  ASSERT_TRUE(direct) << direct.error().message;
  expect_same_fit_data(*from_set, *direct, "sigma_sys");
  // Written and read back: the same column, the same values.
  auto back = parse_samples(format_samples(*set), "back.csv");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_TRUE(back->has_sigma_sys);
  EXPECT_EQ(back->extra_columns, set->extra_columns);
  EXPECT_EQ(back->extra_values, set->extra_values);
  ASSERT_EQ(back->size(), 2u);
  EXPECT_EQ(back->samples[0].sigma_sys, 2.5e-05);
  // Without the column: no values, as before.
  auto bare = parse_fit_data("theta_i,phi_i,theta_o,phi_o,brdf\n10,0,20,180,0.5\n", "b.csv");
  ASSERT_TRUE(bare);
  EXPECT_TRUE(bare->sigma_sys.empty());
  const std::string bad =
      "theta_i,phi_i,theta_o,phi_o,brdf,sigma_sys\n10,0,20,180,0.5,-1\n10,0,20,180,0.5,x\n"
      "10,0,20,180,0.5,inf\n";
  auto a = parse_samples(bad, "bad.csv");
  auto b = parse_fit_data(bad, "bad.csv");
  ASSERT_FALSE(a);
  ASSERT_FALSE(b);
  EXPECT_EQ(a.error().message, b.error().message);
  EXPECT_THAT(a.error().message, HasSubstr("line 2: sigma_sys = -1: must be in [0, inf]"));
  EXPECT_THAT(a.error().message, HasSubstr("line 3: sigma_sys = \"x\": not a number"));
  EXPECT_THAT(a.error().message, HasSubstr("line 4: sigma_sys = inf: not a finite number"));
}

// A file of a few megabytes, read in parallel chunks, mapped or not.
TEST(SampleFile, LargeFileReadIntoFitData) {
  SampleSet set;
  set.has_brdf = set.has_weight = true;
  for (int i = 0; i < 40000; ++i) {
    Sample s = spread_sample(i);
    s.weight = 1 + i % 3;
    set.samples.push_back(s);
  }
  testing::TempDir dir;
  const std::string path = dir.file("large.csv");
  ASSERT_TRUE(write_sample_file(path, set));
  auto rows = read_sample_file(path, on_threads(1));
  ASSERT_TRUE(rows) << rows.error().message;
  auto expected = make_fit_data(*rows);
  ASSERT_TRUE(expected) << expected.error().message;
  SampleReadOptions map;
  map.map_file = true;
  for (const auto& [options, what] :
       {std::pair{SampleReadOptions{}, "read"}, std::pair{map, "mapped"},
        std::pair{on_threads(2, 4096), "2 threads"}, std::pair{on_threads(5, 4096), "5 threads"}}) {
    auto direct = read_fit_data(path, options);
    ASSERT_TRUE(direct) << direct.error().message;
    expect_same_fit_data(*expected, *direct, what);
  }
  auto missing = read_fit_data(dir.file("none.csv"));
  ASSERT_FALSE(missing);
  EXPECT_THAT(missing.error().message, HasSubstr("none.csv: cannot open"));
}

TEST(SampleFile, MissingFileIsNamed) {
  auto r = read_sample_file("/nonexistent/samples.csv");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_THAT(r.error().message, HasSubstr("/nonexistent/samples.csv: cannot open"));
}

}  // namespace
}  // namespace gonio::brdf
