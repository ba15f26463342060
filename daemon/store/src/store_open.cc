// Store::open (inspect, lock, migrate, clean up after a crash), verify, space.
#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <unordered_set>

#include "frame_files.h"
#include "schema.h"
#include "store_impl.h"

namespace gonio::store {
namespace {

// The writer's lock: an exclusive flock() on "<store>.lock", next to the database and named
// after it alone, so that two writers of one store are refused whatever frames folders they
// were given.
Result<WriterLock> lock_store(const std::string& store) {
  const std::string path = store + ".lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    return make_error(ErrorCode::kIo, "{}: cannot open the writer's lock file {}: {}", store, path,
                      std::strerror(errno));
  WriterLock lock(fd);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0)
    return make_error(errno == EWOULDBLOCK ? ErrorCode::kRefused : ErrorCode::kIo,
                      "{}: another writer has this store open ({} is locked): {}", store, path,
                      std::strerror(errno));
  return lock;
}

// Removes temporary files and frame files that no committed row references: what a crash
// between writing frame files and committing their transaction leaves.
Result<CleanupReport> clean_up(Store::Impl& s) {
  CleanupReport report;
  auto listed = files::list_files(s.frames_dir);
  if (!listed) return tl::unexpected(std::move(listed.error()));
  if (listed->empty()) return report;
  std::unordered_set<std::string> referenced;
  auto st = s.db.prepare("SELECT file FROM frames WHERE file IS NOT NULL");
  if (!st) return tl::unexpected(std::move(st.error()));
  for (;;) {
    auto row = st->step();
    if (!row) return tl::unexpected(std::move(row.error()));
    if (!*row) break;
    referenced.insert(st->text(0));
  }
  std::unordered_set<std::string> touched_dirs;
  for (const std::string& rel : *listed) {
    const std::filesystem::path p(rel);
    const bool temporary = p.filename().string().starts_with(files::kTempPrefix);
    if (!temporary && referenced.contains(rel)) continue;
    const std::string full = s.frames_dir + "/" + rel;
    if (::unlink(full.c_str()) != 0 && errno != ENOENT)
      return make_error(ErrorCode::kIo, "{}: cannot remove: {}", full, std::strerror(errno));
    touched_dirs.insert(std::filesystem::path(full).parent_path().string());
    (temporary ? report.temporary_files : report.unreferenced_files).push_back(rel);
  }
  for (const std::string& d : touched_dirs)
    GONIO_TRY(files::fsync_dir(d));
  return report;
}

}  // namespace

Result<void> StoreOptions::validate() const {
  if (busy_timeout_ms < 0)
    return make_error(ErrorCode::kInvalidArgument, "store: busy_timeout_ms = {}: must be >= 0",
                      busy_timeout_ms);
  return {};
}

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;
Store::~Store() = default;

const std::string& Store::path() const {
  return impl_->path;
}
const std::string& Store::frames_dir() const {
  return impl_->frames_dir;
}
const CleanupReport& Store::cleanup() const {
  return impl_->cleanup;
}

std::string Store::Impl::run_folder(std::int64_t run) {
  return fmt::format("run-{:06}", run);
}

Result<void> Store::Impl::require_writer(std::string_view what) const {
  if (options.read_only)
    return make_error(ErrorCode::kNotReady, "{}: {}: the store is open read-only", path, what);
  return {};
}

Result<Store::Impl::RunRow> Store::Impl::run_row(std::int64_t run) {
  auto st = db.prepare("SELECT uuid, state FROM runs WHERE id = ?");
  if (!st) return tl::unexpected(std::move(st.error()));
  st->bind_all(run);
  auto row = st->step();
  if (!row) return tl::unexpected(std::move(row.error()));
  if (!*row) return make_error(ErrorCode::kInvalidArgument, "{}: no run {}", path, run);
  auto state = parse_run_state(st->text(1));
  if (!state) return tl::unexpected(std::move(state.error()));
  return RunRow{st->text(0), *state};
}

Result<Space> Store::Impl::space() {
  auto free = options.free_space ? options.free_space(frames_dir) : files::free_bytes(frames_dir);
  if (!free) return tl::unexpected(std::move(free.error()));
  return Space{*free, options.reserve_bytes};
}

Result<Space> Store::space() {
  return impl_->space();
}

Result<Store> Store::open(const std::string& path, StoreOptions options) {
  GONIO_TRY(options.validate());
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->frames_dir = options.frames_dir.empty() ? path + "-frames" : options.frames_dir;
  impl->options = std::move(options);
  const bool ro = impl->options.read_only;

  // What the file is, through a read-only connection: a newer or foreign file is refused
  // before anything could write to it.
  auto version = schema::inspect(path, impl->options.busy_timeout_ms);
  if (!version) return tl::unexpected(std::move(version.error()));
  if (ro) {
    if (!std::filesystem::exists(path))
      return make_error(ErrorCode::kInvalidArgument, "{}: no such store", path);
    if (*version != kSchemaVersion)
      return make_error(ErrorCode::kNotReady,
                        "{}: store schema version {}, this gonio reads {}: open it once for "
                        "writing to migrate it",
                        path, *version, kSchemaVersion);
  } else {
    auto lock = lock_store(path);
    if (!lock) return tl::unexpected(std::move(lock.error()));
    GONIO_TRY(files::make_dirs(impl->frames_dir));
    impl->lock = std::move(*lock);
  }

  auto db = sql::Database::open(
      path, ro ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (!db) return tl::unexpected(std::move(db.error()));
  impl->db = std::move(*db);
  sql::Database& d = impl->db;
  GONIO_TRY(d.exec(fmt::format("PRAGMA busy_timeout = {}", impl->options.busy_timeout_ms)));
  GONIO_TRY(d.exec("PRAGMA foreign_keys = ON"));
  if (!ro) {
    auto mode = d.query_text("PRAGMA journal_mode = WAL");
    if (!mode) return tl::unexpected(std::move(mode.error()));
    if (*mode != "wal")
      return make_error(ErrorCode::kIo, "{}: cannot switch to WAL (journal_mode is {})", path,
                        *mode);
    // FULL: in WAL mode the WAL is fsynced at every commit, so a commit that returned
    // survives power loss (https://www.sqlite.org/pragma.html#pragma_synchronous).
    GONIO_TRY(d.exec("PRAGMA synchronous = FULL"));
    // Re-read under the writer's lock: the version inspected may be stale.
    auto now = d.query_int("PRAGMA user_version");
    if (!now) return tl::unexpected(std::move(now.error()));
    if (*now > kSchemaVersion)
      return make_error(ErrorCode::kRefused, "{}: written by a newer gonio (schema {})", path,
                        *now);
    if (*now < kSchemaVersion) {
      GONIO_TRY(schema::migrate(d, static_cast<int>(*now)));
      // SQLite fsyncs the folder when it creates the WAL, not when it creates the database
      // file: make a new store's name durable ourselves.
      const std::filesystem::path parent = std::filesystem::path(path).parent_path();
      GONIO_TRY(files::fsync_dir(parent.empty() ? "." : parent.string()));
      spdlog::info("store {}: schema migrated from version {} to {}", path, *now, kSchemaVersion);
    }
    auto cleaned = clean_up(*impl);
    if (!cleaned) return tl::unexpected(std::move(cleaned.error()));
    impl->cleanup = std::move(*cleaned);
    const auto& c = impl->cleanup;
    if (!c.temporary_files.empty() || !c.unreferenced_files.empty()) {
      const std::string message = fmt::format(
          "removed {} temporary and {} unreferenced frame files left by an interrupted commit",
          c.temporary_files.size(), c.unreferenced_files.size());
      spdlog::warn("store {}: {}", path, message);
      Store s(std::move(impl));
      GONIO_TRY(s.add_event(0, std::nullopt, "cleanup", message));
      return s;
    }
  }
  return Store(std::move(impl));
}

Result<std::vector<VerifyProblem>> Store::verify(std::optional<std::int64_t> run) {
  auto st = impl_->db.prepare(
      "SELECT run, target, file, sha256, bytes FROM frames WHERE file IS NOT NULL"
      " AND (?1 IS NULL OR run = ?1) ORDER BY run, target, attempt, exposure_index");
  if (!st) return tl::unexpected(std::move(st.error()));
  st->bind(1, run);
  std::vector<VerifyProblem> problems;
  for (;;) {
    auto row = st->step();
    if (!row) return tl::unexpected(std::move(row.error()));
    if (!*row) break;
    VerifyProblem p{st->int64(0), static_cast<int>(st->int64(1)), st->text(2), {}};
    const std::string full = impl_->frames_dir + "/" + p.file;
    auto d = files::digest_file(full);
    if (!d) {
      p.what = std::filesystem::exists(full) ? d.error().message : "missing";
    } else if (d->bytes != st->int64(4)) {
      p.what = fmt::format("{} bytes, expected {}", d->bytes, st->int64(4));
    } else if (d->sha256 != st->text(3)) {
      p.what = fmt::format("sha256 {}, expected {}", d->sha256, st->text(3));
    } else {
      continue;
    }
    problems.push_back(std::move(p));
  }
  return problems;
}

}  // namespace gonio::store
