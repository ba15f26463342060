#include "gonio/brdf/sample_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <system_error>
#include <thread>
#include <utility>

#include "gonio/brdf/fit_data.h"
#include "gonio/brdf/shading_frame.h"
#include "gonio/common/text.h"

namespace gonio::brdf {
namespace {

constexpr std::string_view kVersionLine = "# gonio samples format_version=1";

enum Column : int { kThetaI, kPhiI, kThetaO, kPhiO, kBrdf, kSigma, kChannel, kWeight, kCount };
constexpr std::array<std::string_view, kCount> kColumnNames = {
    "theta_i", "phi_i", "theta_o", "phi_o", "brdf", "sigma", "channel", "weight"};
// An extra column (kept as one) that is also read as a number: Sample::sigma_sys.
constexpr std::string_view kSigmaSysColumn = "sigma_sys";

// Splits one CSV record; quoted fields may hold commas and doubled quotes (no newlines).
Result<std::vector<std::string>> split_record(std::string_view line) {
  std::vector<std::string> fields;
  std::string field;
  std::size_t i = 0;
  for (;;) {
    field.clear();
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i < line.size() && line[i] == '"') {
      ++i;
      for (;;) {
        if (i >= line.size()) return make_error(ErrorCode::kInvalidArgument, "unterminated quote");
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            field += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        field += line[i++];
      }
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      if (i < line.size() && line[i] != ',')
        return make_error(ErrorCode::kInvalidArgument, "text after a closing quote");
    } else {
      const std::size_t end = line.find(',', i);
      field = std::string(trim(line.substr(i, end == std::string_view::npos ? end : end - i)));
      i = end == std::string_view::npos ? line.size() : end;
    }
    fields.push_back(field);
    if (i >= line.size()) break;
    ++i;  // the comma
  }
  return fields;
}

std::optional<double> parse_double(std::string_view s) {
  double v = 0;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) {
    // from_chars accepts "nan" and "inf": they are caught by the range checks below.
    return std::nullopt;
  }
  return v;
}

std::string format_double(double v) { return fmt::format("{:.17g}", v); }

std::string quote_if_needed(const std::string& s) {
  if (s.find_first_of(",\"") == std::string::npos && trim(s) == s) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

// Where the header put each column: index[c] for the format's columns (-1: absent), then
// the columns the format does not know.
struct Header {
  std::array<int, kCount> index;
  std::vector<int> extra_index;
  int sigma_sys = -1;  // the extra column sigma_sys, read as a number too
  std::size_t fields = 0;

  Header() { index.fill(-1); }
  int at(Column c) const { return index[static_cast<std::size_t>(c)]; }
};

// A comment line: refused when it is the version line of another format_version (the
// message, without the origin and line, which the caller adds).
std::optional<std::string> bad_version_line(std::string_view content) {
  if (content.substr(0, 24) == "# gonio samples format_v" && content != kVersionLine)
    return fmt::format("\"{}\": this gonio reads format_version=1 only", content);
  return std::nullopt;
}

// The header row: every column named once, the four angles present (and brdf when it is
// required); sets which optional columns *set has, and its extra columns.
Result<Header> parse_header(const std::vector<std::string>& fields, std::size_t line_no,
                            const SampleReadOptions& options, SampleSet* set) {
  Header h;
  h.fields = fields.size();
  for (std::size_t c = 0; c < fields.size(); ++c) {
    const std::string& name = fields[c];
    if (name.empty())
      return make_error(ErrorCode::kInvalidArgument, "{}: line {}: column {} has no name",
                        set->origin, line_no, c + 1);
    bool known = false;
    for (int k = 0; k < kCount; ++k) {
      if (name != kColumnNames[static_cast<std::size_t>(k)]) continue;
      if (h.index[static_cast<std::size_t>(k)] >= 0)
        return make_error(ErrorCode::kInvalidArgument, "{}: line {}: column '{}' appears twice",
                          set->origin, line_no, name);
      h.index[static_cast<std::size_t>(k)] = static_cast<int>(c);
      known = true;
    }
    if (!known) {
      for (int e : h.extra_index)
        if (fields[static_cast<std::size_t>(e)] == name)
          return make_error(ErrorCode::kInvalidArgument, "{}: line {}: column '{}' appears twice",
                            set->origin, line_no, name);
      if (name == kSigmaSysColumn) h.sigma_sys = static_cast<int>(c);
      h.extra_index.push_back(static_cast<int>(c));
      set->extra_columns.push_back(name);
    }
  }
  for (Column k : {kThetaI, kPhiI, kThetaO, kPhiO})
    if (h.at(k) < 0)
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: line {}: the header has no '{}' column (needed: theta_i, "
                        "phi_i, theta_o, phi_o in degrees)",
                        set->origin, line_no, kColumnNames[static_cast<std::size_t>(k)]);
  if (options.require_brdf && h.at(kBrdf) < 0)
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: line {}: the header has no 'brdf' column, which fitting needs",
                      set->origin, line_no);
  set->has_brdf = h.at(kBrdf) >= 0 && options.require_brdf;
  set->has_sigma = h.at(kSigma) >= 0;
  set->has_weight = h.at(kWeight) >= 0;
  set->has_channel = h.at(kChannel) >= 0;
  set->has_sigma_sys = h.sigma_sys >= 0;
  return h;
}

// The bad rows of a file: all counted, the first max_listed described.
struct BadRows {
  explicit BadRows(std::size_t max) : max_listed(max) {}

  std::size_t max_listed;
  std::size_t count = 0;
  std::vector<std::string> listed;

  // describe() gives the row's line of the message; it is called for the rows listed only.
  template <typename Describe>
  void add(Describe&& describe) {
    ++count;
    if (listed.size() < max_listed) listed.push_back(describe());
  }
  tl::unexpected<Error> error(const std::string& origin) const {
    std::string list;
    for (const auto& e : listed)
      list += (list.empty() ? "" : "; ") + e;
    if (count > listed.size()) list += fmt::format("; and {} more", count - listed.size());
    return make_error(ErrorCode::kInvalidArgument, "{}: {} bad row{}: {}", origin, count,
                      count == 1 ? "" : "s", list);
  }
};

// How each numeric column of a data row is read: the field it is in, the range it must lie in
// and where it goes in the Sample. One table, built from the header, serves the fast path and
// read_row, which describes a bad row, so that both accept exactly the same values.
struct NumberColumn {
  std::string_view name;
  std::size_t field;
  double lo, hi;
  bool lo_open;  // (lo, hi] rather than [lo, hi]
  double Sample::*member;
};

struct RowPlan {
  std::vector<NumberColumn> numbers;  // in the order of their messages
  int channel = -1;                   // the channel's field, -1: none
  std::vector<std::size_t> extras;    // the fields of the extra columns, in file order
  std::size_t fields = 0;             // fields a row must have
  bool sigma = false, weight = false, sigma_sys = false;  // whether the rows have them
};

// The plan of a read that keeps the rows' text (the channel, the extra columns) or not.
RowPlan row_plan(const Header& h, const SampleSet& set, const SampleReadOptions& options,
                 bool keep_text) {
  RowPlan plan;
  const double t = options.max_theta_deg;
  auto add = [&](Column c, double lo, double hi, bool lo_open, double Sample::*member) {
    plan.numbers.push_back({kColumnNames[static_cast<std::size_t>(c)],
                            static_cast<std::size_t>(h.at(c)), lo, hi, lo_open, member});
  };
  add(kThetaI, 0, t, false, &Sample::theta_i_deg);
  add(kPhiI, -360, 360, false, &Sample::phi_i_deg);
  add(kThetaO, 0, t, false, &Sample::theta_o_deg);
  add(kPhiO, -360, 360, false, &Sample::phi_o_deg);
  if (set.has_brdf) add(kBrdf, 0, HUGE_VAL, false, &Sample::brdf);
  if (set.has_sigma) add(kSigma, 0, HUGE_VAL, true, &Sample::sigma);
  if (set.has_weight) add(kWeight, 0, HUGE_VAL, false, &Sample::weight);
  if (set.has_sigma_sys)
    plan.numbers.push_back({kSigmaSysColumn, static_cast<std::size_t>(h.sigma_sys), 0, HUGE_VAL,
                            false, &Sample::sigma_sys});
  if (set.has_channel && keep_text) plan.channel = h.at(kChannel);
  if (keep_text)
    for (int e : h.extra_index)
      plan.extras.push_back(static_cast<std::size_t>(e));
  plan.fields = h.fields;
  plan.sigma = set.has_sigma;
  plan.weight = set.has_weight;
  plan.sigma_sys = set.has_sigma_sys;
  return plan;
}

bool in_range(double v, const NumberColumn& n) {
  return !(v < n.lo || v > n.hi || (n.lo_open && v == n.lo));
}

// One numeric field of a row into *out: a finite number in its range, else a message in
// *row_errors.
void read_number(const std::vector<std::string>& fields, const NumberColumn& n, double* out,
                 std::vector<std::string>* row_errors) {
  const std::string& raw = fields[n.field];
  const std::string_view name = n.name;
  const auto v = parse_double(raw);
  if (!v) {
    row_errors->push_back(fmt::format("{} = \"{}\": not a number", name, raw));
  } else if (!std::isfinite(*v)) {
    row_errors->push_back(fmt::format("{} = {}: not a finite number", name, raw));
  } else if (!in_range(*v, n)) {
    row_errors->push_back(
        fmt::format("{} = {}: must be in {}{}, {}]", name, raw, n.lo_open ? "(" : "[", n.lo, n.hi));
  } else {
    *out = *v;
  }
}

// The sample of a data row; its problems, if any, in *row_errors.
Sample read_row(const std::vector<std::string>& fields, const RowPlan& plan,
                std::vector<std::string>* row_errors) {
  Sample s;
  for (const NumberColumn& n : plan.numbers)
    read_number(fields, n, &(s.*n.member), row_errors);
  if (plan.channel >= 0) s.channel = fields[static_cast<std::size_t>(plan.channel)];
  return s;
}

// gonio::trim, inlined: it runs on every field of every row.
constexpr bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r';
}
std::string_view trim_field(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && is_space(s[b]))
    ++b;
  while (e > b && is_space(s[e - 1]))
    --e;
  return s.substr(b, e - b);
}

// The fields of a row without a quote, as views into it, trimmed as split_record trims an
// unquoted field; false for a row with a quote, which split_record reads.
bool split_plain(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  if (line.find('"') != std::string_view::npos) return false;
  std::size_t i = 0;
  for (;;) {
    const std::size_t comma = line.find(',', i);
    if (comma == std::string_view::npos) break;
    fields->push_back(trim_field(line.substr(i, comma - i)));
    i = comma + 1;
  }
  fields->push_back(trim_field(line.substr(i)));
  return true;
}

// The sample of a row of plain fields, when the row is good; false for a row with any
// problem, which the caller reads again through split_record and read_row to describe it.
bool read_plain_row(const std::vector<std::string_view>& fields, const RowPlan& plan, Sample* s) {
  if (fields.size() != plan.fields) return false;
  for (const NumberColumn& n : plan.numbers) {
    const auto v = parse_double(fields[n.field]);
    if (!v || !std::isfinite(*v) || !in_range(*v, n)) return false;
    (*s).*n.member = *v;
  }
  if (plan.channel >= 0) s->channel = fields[static_cast<std::size_t>(plan.channel)];
  return true;
}

// A message about one line. Chunk 0 numbers its lines as the file does; a later chunk, whose
// first line's number is not known while it is read, from 1 (merge_chunks adds its offset).
struct LineMessage {
  std::size_t line = 0;
  std::string message;
};

// A fitted row of the fitter's arrays; make_fit_data and a read into a FitData both add their
// rows through it, so that both give the same doubles.
void append_fit_row(const Sample& s, bool sigma, bool weight, bool sigma_sys, FitData* d) {
  d->wi.push_back(direction_from_angles_deg(s.theta_i_deg, s.phi_i_deg));
  d->wo.push_back(direction_from_angles_deg(s.theta_o_deg, s.phi_o_deg));
  d->f.push_back(s.brdf);
  if (sigma) d->sigma.push_back(s.sigma);
  if (weight) d->weight.push_back(s.weight);
  if (sigma_sys) d->sigma_sys.push_back(s.sigma_sys);
}

template <typename T>
void reserve_large(std::size_t n, std::vector<T>* v);

// Where the good rows of a read go. SampleRows keeps them as Samples, with their line numbers
// and extra columns (a SampleSet's); FitRows keeps only what a fit uses (a FitData). Both
// take a chunk's rows in order, then the later chunks' rows after them, the line numbers of
// those shifted by the lines of the chunks before them.
struct SampleRows {
  static constexpr bool kKeepsText = true;
  std::vector<Sample> samples;
  std::vector<std::vector<std::string>> extras;
  bool keep_extras = false;

  void reserve(std::size_t n, const RowPlan& plan) {
    keep_extras = !plan.extras.empty();
    reserve_large(n, &samples);
    if (keep_extras) reserve_large(n, &extras);
  }
  // A file without extra columns keeps no per-row list of them (24 bytes a row, and a third
  // of the reader's first-touch page faults on a large file, for nothing).
  void add(Sample&& s, std::size_t line_no, std::vector<std::string>&& row_extras) {
    s.line = line_no;
    samples.push_back(std::move(s));
    if (keep_extras) extras.push_back(std::move(row_extras));
  }
  void append(SampleRows&& later, std::size_t line_offset) {
    for (Sample& s : later.samples) {
      s.line += line_offset;
      samples.push_back(std::move(s));
    }
    std::move(later.extras.begin(), later.extras.end(), std::back_inserter(extras));
  }
};

struct FitRows {
  static constexpr bool kKeepsText = false;
  FitData data;
  bool sigma = false, weight = false, sigma_sys = false;

  void reserve(std::size_t n, const RowPlan& plan) {
    sigma = plan.sigma;
    weight = plan.weight;
    sigma_sys = plan.sigma_sys;
    reserve_large(n, &data.wi);
    reserve_large(n, &data.wo);
    reserve_large(n, &data.f);
    if (sigma) reserve_large(n, &data.sigma);
    if (weight) reserve_large(n, &data.weight);
    if (sigma_sys) reserve_large(n, &data.sigma_sys);
  }
  void add(Sample&& s, std::size_t /*line_no*/, std::vector<std::string>&& /*extras*/) {
    append_fit_row(s, sigma, weight, sigma_sys, &data);
  }
  void append(FitRows&& later, std::size_t /*line_offset*/) {
    auto join = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
    join(data.wi, later.data.wi);
    join(data.wo, later.data.wo);
    join(data.f, later.data.f);
    join(data.sigma, later.data.sigma);
    join(data.weight, later.data.weight);
    join(data.sigma_sys, later.data.sigma_sys);
  }
};

// What the reader of a span of data lines found: the good rows in order, the bad rows (all
// counted, the first max_listed described), or the line that stops the whole read.
template <typename Rows>
struct RowsRead {
  Rows rows;
  std::size_t bad_count = 0;
  std::vector<LineMessage> bad_listed;
  std::optional<LineMessage> fatal;
  std::size_t lines = 0;  // lines read
};

// What a reader needs besides its text; shared, read-only, by the readers of a parallel read.
struct RowContext {
  const RowPlan& plan;
  const SampleReadOptions& options;
};

template <typename Out, typename Describe>
void add_bad_row(Out* out, std::size_t line_no, const RowContext& cx, Describe&& describe) {
  ++out->bad_count;
  if (out->bad_listed.size() < cx.options.max_listed_errors)
    out->bad_listed.push_back({line_no, describe()});
}

// A row the fast path did not take: quoted fields or a problem, read and described as a
// row has always been.
template <typename Rows>
void read_row_in_full(std::string_view line, std::size_t line_no, const RowContext& cx,
                      RowsRead<Rows>* out) {
  auto fields = split_record(line);
  if (!fields) {
    out->fatal = LineMessage{line_no, fields.error().message};
    return;
  }
  if (fields->size() != cx.plan.fields) {
    add_bad_row(out, line_no, cx, [&] {
      return fmt::format("{} fields, the header has {}", fields->size(), cx.plan.fields);
    });
    return;
  }
  std::vector<std::string> row_errors;
  Sample s = read_row(*fields, cx.plan, &row_errors);
  if (!row_errors.empty()) {
    add_bad_row(out, line_no, cx, [&] {
      std::string joined;
      for (const auto& e : row_errors)
        joined += (joined.empty() ? "" : ", ") + e;
      return joined;
    });
    return;
  }
  std::vector<std::string> extras;
  for (std::size_t e : cx.plan.extras)
    extras.push_back((*fields)[e]);
  out->rows.add(std::move(s), line_no, std::move(extras));
}

// One line after the header: blank, a comment, or a data row (by the fast path when it can).
template <typename Rows>
void read_data_line(std::string_view line, std::size_t line_no, const RowContext& cx,
                    std::vector<std::string_view>* scratch, RowsRead<Rows>* out) {
  const std::string_view content = trim_field(line);
  if (content.empty()) return;
  if (content.front() == '#') {
    if (auto m = bad_version_line(content)) out->fatal = LineMessage{line_no, std::move(*m)};
    return;
  }
  Sample s;
  if (split_plain(line, scratch) && read_plain_row(*scratch, cx.plan, &s)) {
    std::vector<std::string> extras;
    extras.reserve(cx.plan.extras.size());
    for (std::size_t e : cx.plan.extras)
      extras.emplace_back((*scratch)[e]);
    out->rows.add(std::move(s), line_no, std::move(extras));
    return;
  }
  read_row_in_full(line, line_no, cx, out);
}

// Asks the kernel to back [p, p + bytes) with huge pages where it can (transparent huge pages
// in madvise mode, as on Debian's and this project's machines): the buffers of a large file
// are written once each, and in 4 KiB pages their first touches, one page fault each, were a
// third of the time of a read in a fresh process. Only a hint: nothing changes when refused.
void prefer_huge_pages(const void* p, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  const auto at = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t begin = (at + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t end = (at + bytes) & ~(kHuge - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

// Room for n elements, in huge pages where the kernel gives them.
template <typename T>
void reserve_large(std::size_t n, std::vector<T>* v) {
  v->reserve(n);
  prefer_huge_pages(v->data(), n * sizeof(T));
}

// Rows expected in `bytes` of data, from the length of the lines at its start, for one
// allocation; never more than the most rows the bytes can hold (a stored row has its four
// angles and a comma between each two fields).
std::size_t expected_rows(std::string_view data, std::size_t bytes, std::size_t fields) {
  const std::string_view head = data.substr(0, 64 * 1024);
  const auto lines = static_cast<std::size_t>(std::count(head.begin(), head.end(), '\n')) + 1;
  const std::size_t estimate = bytes / std::max<std::size_t>(1, head.size() / lines);
  return std::min(estimate + estimate / 8 + 16, bytes / (fields + 4) + 1);
}

// The data lines of `text` (whole lines), the first numbered first_line.
template <typename Rows>
void read_rows(std::string_view text, std::size_t first_line, std::size_t reserve,
               const RowContext& cx, RowsRead<Rows>* out) {
  out->rows.reserve(reserve, cx.plan);
  std::vector<std::string_view> scratch;
  std::size_t pos = 0;
  while (pos < text.size() && !out->fatal) {
    const std::size_t eol = text.find('\n', pos);
    const std::string_view line = text.substr(pos, eol == std::string_view::npos ? eol : eol - pos);
    pos = eol == std::string_view::npos ? text.size() : eol + 1;
    read_data_line(line, first_line + out->lines, cx, &scratch, out);
    ++out->lines;
  }
}

// Where the data is cut for n readers: at line starts only, so that each reader has whole
// lines. A line longer than a chunk pushes the next cut past it (leaving a chunk empty).
std::vector<std::size_t> chunk_starts(std::string_view data, std::size_t n) {
  std::vector<std::size_t> starts = {0};
  for (std::size_t k = 1; k < n; ++k) {
    const std::size_t nominal = std::max<std::size_t>(starts.back(), data.size() * k / n);
    const std::size_t eol = nominal == 0 ? 0 : data.find('\n', nominal - 1);
    starts.push_back(eol == std::string_view::npos ? data.size() : nominal == 0 ? 0 : eol + 1);
  }
  starts.push_back(data.size());
  return starts;
}

std::size_t reader_count(std::size_t bytes, const SampleReadOptions& options) {
  const std::size_t threads = options.threads > 0
                                  ? static_cast<std::size_t>(options.threads)
                                  : std::max(1u, std::thread::hardware_concurrency());
  return std::clamp<std::size_t>(bytes / std::max<std::size_t>(1, options.min_chunk_bytes), 1,
                                 threads);
}

// The data lines, after the header at line data_line - 1 or before, split in chunks read in
// parallel: chunk 0 on this thread, numbered from data_line, the others numbered from 1 (their
// offsets are known once the chunks before them are read).
template <typename Rows>
std::vector<RowsRead<Rows>> read_chunks(std::string_view data, std::size_t data_line,
                                        const RowContext& cx) {
  const std::vector<std::size_t> starts = chunk_starts(data, reader_count(data.size(), cx.options));
  const std::size_t n = starts.size() - 1;
  auto chunk = [&](std::size_t k) { return data.substr(starts[k], starts[k + 1] - starts[k]); };
  std::vector<RowsRead<Rows>> parts(n);
  auto read_chunk = [&](std::size_t k) {
    const std::string_view text = chunk(k);
    read_rows(text, 1, expected_rows(text, text.size(), cx.plan.fields), cx, &parts[k]);
  };
  {
    std::vector<std::jthread> readers;
    for (std::size_t k = 1; k < n; ++k) {
      try {
        readers.emplace_back(read_chunk, k);
      } catch (const std::system_error&) {
        read_chunk(k);  // no thread to be had: the same chunk, read here
      }
    }
    // Chunk 0's vectors are the set's, sized for every row, so that they are not moved.
    read_rows(chunk(0), data_line, expected_rows(data, data.size(), cx.plan.fields), cx, &parts[0]);
  }
  return parts;
}

// The chunks' rows, in order, with their lines numbered in the file; the read's error if a line
// stopped it or a row is bad, as a serial read would give it.
template <typename Rows>
Result<Rows> merge_chunks(std::vector<RowsRead<Rows>> parts, std::size_t data_line,
                          const SampleReadOptions& options, const std::string& origin) {
  Rows rows;
  BadRows bad(options.max_listed_errors);
  std::size_t next_line = data_line;  // the file's line number of the next chunk's first line
  for (std::size_t k = 0; k < parts.size(); ++k) {
    RowsRead<Rows>& p = parts[k];
    const std::size_t offset = k == 0 ? 0 : next_line - 1;  // added to the chunk's line numbers
    next_line += p.lines;
    if (p.fatal)
      return make_error(ErrorCode::kInvalidArgument, "{}: line {}: {}", origin,
                        p.fatal->line + offset, p.fatal->message);
    bad.count += p.bad_count;
    for (const LineMessage& m : p.bad_listed)
      if (bad.listed.size() < bad.max_listed)
        bad.listed.push_back(fmt::format("line {}: {}", m.line + offset, m.message));
    if (k == 0)
      rows = std::move(p.rows);
    else
      rows.append(std::move(p.rows), offset);
  }
  if (bad.count > 0) return bad.error(origin);
  return rows;
}

// The lines up to and including the header row: comments, blank lines, the header. The
// header, and where the data lines begin (offset in the text, line number).
struct Preamble {
  Header header;
  std::size_t data_pos = 0;
  std::size_t data_line = 0;
};

Result<Preamble> read_preamble(std::string_view text, const SampleReadOptions& options,
                               SampleSet* set) {
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t eol = text.find('\n', pos);
    std::string_view line =
        text.substr(pos, eol == std::string_view::npos ? std::string_view::npos : eol - pos);
    pos = eol == std::string_view::npos ? text.size() + 1 : eol + 1;
    ++line_no;
    if (line_no == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);  // BOM
    const std::string_view content = trim(line);
    if (content.empty()) continue;
    if (content.front() == '#') {
      if (auto m = bad_version_line(content))
        return make_error(ErrorCode::kInvalidArgument, "{}: line {}: {}", set->origin, line_no, *m);
      continue;
    }
    auto fields = split_record(line);
    if (!fields)
      return make_error(ErrorCode::kInvalidArgument, "{}: line {}: {}", set->origin, line_no,
                        fields.error().message);
    auto h = parse_header(*fields, line_no, options, set);
    if (!h) return tl::unexpected(h.error());
    return Preamble{std::move(*h), std::min(pos, text.size()), line_no + 1};
  }
  return make_error(ErrorCode::kInvalidArgument,
                    "{}: no header row (theta_i,phi_i,theta_o,phi_o[,brdf,...])", set->origin);
}

// A file's bytes, read with read(2) into one buffer: for what cannot be mapped (a pipe, a
// terminal, /dev/stdin). Through a stream, the copies cost as much as the parsing.
Result<std::string> read_whole_file(int fd, const std::string& path, std::size_t size_hint) {
  // One byte more than the size, so that the read that finds the end is the second one.
  const std::size_t capacity = size_hint > 0 ? size_hint + 1 : 64 * 1024;
  std::string text;
  text.reserve(capacity);
  prefer_huge_pages(text.data(), capacity);
  text.resize(capacity);
  std::size_t size = 0;
  for (;;) {
    if (size == text.size()) text.resize(2 * text.size());
    const ssize_t n = ::read(fd, text.data() + size, text.size() - size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return make_error(ErrorCode::kIo, "{}: read error: {}", path, std::strerror(errno));
    if (n == 0) break;
    size += static_cast<std::size_t>(n);
  }
  text.resize(size);
  return text;
}

// A sample file's text. With `map`, a regular file is mapped, its pages taken straight from
// the page cache: a copy into fresh memory had the kernel zero 170 MB (for 1.46 million rows)
// first, which took as long as the parsing. Otherwise, and for anything but a regular file,
// it is read into a buffer. The mapping is read-only and lives as long as the text is read;
// it does not freeze the file: a change made in place by another program shows through, and
// a file cut short ends the process with SIGBUS (SampleReadOptions::map_file says who may).
class FileText {
 public:
  FileText() = default;
  FileText(const FileText&) = delete;
  FileText& operator=(const FileText&) = delete;
  FileText(FileText&& o) noexcept
      : map_(std::exchange(o.map_, nullptr)), size_(o.size_), copy_(std::move(o.copy_)) {}
  FileText& operator=(FileText&&) = delete;
  ~FileText() {
    if (map_ != nullptr) ::munmap(map_, size_);
  }

  static Result<FileText> open(const std::string& path, bool map) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
      return make_error(ErrorCode::kIo, "{}: cannot open: {}", path, std::strerror(errno));
    FileText t;
    struct stat st {};
    const bool sized = ::fstat(fd, &st) == 0 && st.st_size > 0;
    if (map && sized && S_ISREG(st.st_mode)) {
      t.size_ = static_cast<std::size_t>(st.st_size);
      void* m = ::mmap(nullptr, t.size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      if (m != MAP_FAILED) t.map_ = m;
    }
    if (t.map_ == nullptr) {
      auto text = read_whole_file(fd, path, sized ? static_cast<std::size_t>(st.st_size) : 0);
      if (!text) {
        ::close(fd);
        return tl::unexpected(text.error());
      }
      t.copy_ = std::move(*text);
    }
    ::close(fd);
    return t;
  }

  std::string_view view() const {
    return map_ != nullptr ? std::string_view(static_cast<const char*>(map_), size_) : copy_;
  }

 private:
  void* map_ = nullptr;
  std::size_t size_ = 0;
  std::string copy_;
};

// The rows of `text` into Rows; *set gets the origin, the header's columns and flags.
template <typename Rows>
Result<Rows> parse_rows(std::string_view text, const SampleReadOptions& options, SampleSet* set) {
  auto preamble = read_preamble(text, options, set);
  if (!preamble) return tl::unexpected(preamble.error());
  const RowPlan plan = row_plan(preamble->header, *set, options, Rows::kKeepsText);
  const RowContext cx{plan, options};
  auto parts = read_chunks<Rows>(text.substr(preamble->data_pos), preamble->data_line, cx);
  return merge_chunks(std::move(parts), preamble->data_line, options, set->origin);
}

}  // namespace

Result<SampleSet> parse_samples(std::string_view text, std::string origin,
                                const SampleReadOptions& options) {
  SampleSet set;
  set.origin = std::move(origin);
  auto rows = parse_rows<SampleRows>(text, options, &set);
  if (!rows) return tl::unexpected(rows.error());
  set.samples = std::move(rows->samples);
  set.extra_values = std::move(rows->extras);
  return set;
}

Result<FitData> parse_fit_data(std::string_view text, std::string origin,
                               const SampleReadOptions& options) {
  SampleReadOptions o = options;
  o.require_brdf = true;
  SampleSet header;
  header.origin = std::move(origin);
  auto rows = parse_rows<FitRows>(text, o, &header);
  if (!rows) return tl::unexpected(rows.error());
  return std::move(rows->data);
}

Result<FitData> make_fit_data(const SampleSet& samples) {
  if (!samples.has_brdf)
    return make_error(ErrorCode::kInvalidArgument, "{}: no brdf column to fit", samples.origin);
  FitData d;
  const std::size_t n = samples.size();
  d.wi.reserve(n);
  d.wo.reserve(n);
  d.f.reserve(n);
  if (samples.has_sigma) d.sigma.reserve(n);
  if (samples.has_weight) d.weight.reserve(n);
  if (samples.has_sigma_sys) d.sigma_sys.reserve(n);
  for (const Sample& s : samples.samples)
    append_fit_row(s, samples.has_sigma, samples.has_weight, samples.has_sigma_sys, &d);
  return d;
}

Result<SampleSet> read_sample_file(const std::string& path, const SampleReadOptions& options) {
  auto text = FileText::open(path, options.map_file);
  if (!text) return tl::unexpected(text.error());
  return parse_samples(text->view(), path, options);
}

Result<FitData> read_fit_data(const std::string& path, const SampleReadOptions& options) {
  auto text = FileText::open(path, options.map_file);
  if (!text) return tl::unexpected(text.error());
  return parse_fit_data(text->view(), path, options);
}

std::string format_samples(const SampleSet& set) {
  std::string out = std::string(kVersionLine) + "\n";
  std::vector<std::string> header = {"theta_i", "phi_i", "theta_o", "phi_o"};
  if (set.has_brdf) header.push_back("brdf");
  if (set.has_sigma) header.push_back("sigma");
  if (set.has_channel) header.push_back("channel");
  if (set.has_weight) header.push_back("weight");
  for (const auto& e : set.extra_columns) header.push_back(e);
  for (std::size_t i = 0; i < header.size(); ++i)
    out += (i ? "," : "") + quote_if_needed(header[i]);
  out += "\n";
  for (std::size_t r = 0; r < set.samples.size(); ++r) {
    const Sample& s = set.samples[r];
    out += format_double(s.theta_i_deg) + "," + format_double(s.phi_i_deg) + "," +
           format_double(s.theta_o_deg) + "," + format_double(s.phi_o_deg);
    if (set.has_brdf) out += "," + format_double(s.brdf);
    if (set.has_sigma) out += "," + format_double(s.sigma);
    if (set.has_channel) out += "," + quote_if_needed(s.channel);
    if (set.has_weight) out += "," + format_double(s.weight);
    if (r < set.extra_values.size())
      for (const auto& v : set.extra_values[r]) out += "," + quote_if_needed(v);
    out += "\n";
  }
  return out;
}

Result<void> write_sample_file(const std::string& path, const SampleSet& set) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return make_error(ErrorCode::kIo, "{}: cannot write: {}", tmp, std::strerror(errno));
    out << format_samples(set);
    out.flush();
    if (!out) return make_error(ErrorCode::kIo, "{}: write error", tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return make_error(ErrorCode::kIo, "{}: cannot rename from {}: {}", path, tmp,
                      std::strerror(errno));
  return {};
}

}  // namespace gonio::brdf
