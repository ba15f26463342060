#include "schema.h"

#include <sys/stat.h>

#include <array>

#include "gonio/store/store.h"

namespace gonio::store::schema {
namespace {

// Version 1. STRICT tables (SQLite ≥ 3.37) refuse a value of the wrong type instead of
// storing it; REAL columns that may be NULL hold "not available" (NaN in the API).
constexpr std::string_view kV1 = R"sql(
CREATE TABLE calibrations (
  id          TEXT PRIMARY KEY,
  created_utc TEXT NOT NULL,
  json        TEXT NOT NULL
) STRICT;

CREATE TABLE runs (
  id               INTEGER PRIMARY KEY,
  uuid             TEXT NOT NULL UNIQUE,
  state            TEXT NOT NULL
                   CHECK (state IN ('created', 'running', 'paused', 'finished', 'aborted')),
  plan             TEXT NOT NULL,
  plan_sha256      TEXT NOT NULL,
  calibration_id   TEXT REFERENCES calibrations(id),
  provenance       TEXT NOT NULL,
  software_version TEXT NOT NULL,
  reject_mask      INTEGER NOT NULL,
  created_utc      TEXT NOT NULL,
  started_utc      TEXT,
  finished_utc     TEXT
) STRICT;

CREATE TABLE targets (
  run           INTEGER NOT NULL REFERENCES runs(id),
  idx           INTEGER NOT NULL CHECK (idx >= 0),
  theta_i       REAL NOT NULL,
  phi_i         REAL NOT NULL,
  theta_o       REAL NOT NULL,
  phi_o         REAL NOT NULL,
  joint_light    REAL NOT NULL,
  joint_detector REAL NOT NULL,
  joint_tilt     REAL NOT NULL,
  joint_azimuth  REAL NOT NULL,
  state         TEXT NOT NULL DEFAULT 'pending' CHECK (state IN ('pending', 'done', 'failed')),
  attempts      INTEGER NOT NULL DEFAULT 0,
  error         TEXT,
  started_utc   TEXT,
  committed_utc TEXT,
  PRIMARY KEY (run, idx)
) STRICT;

CREATE TABLE frames (
  id             INTEGER PRIMARY KEY,
  run            INTEGER NOT NULL,
  target         INTEGER NOT NULL,
  attempt        INTEGER NOT NULL,
  exposure_index INTEGER NOT NULL,
  exposure_us    REAL NOT NULL,
  gain_db        REAL,
  black_level    REAL,
  monitor_a      REAL,
  roi_x          INTEGER NOT NULL,
  roi_y          INTEGER NOT NULL,
  roi_width      INTEGER NOT NULL,
  roi_height     INTEGER NOT NULL,
  file           TEXT UNIQUE,
  sha256         TEXT,
  bytes          INTEGER,
  utc            TEXT NOT NULL,
  FOREIGN KEY (run, target) REFERENCES targets(run, idx),
  UNIQUE (run, target, attempt, exposure_index),
  CHECK ((file IS NULL) = (sha256 IS NULL) AND (file IS NULL) = (bytes IS NULL))
) STRICT;

CREATE TABLE samples (
  id        INTEGER PRIMARY KEY,
  run       INTEGER NOT NULL,
  target    INTEGER NOT NULL,
  theta_i   REAL NOT NULL,
  phi_i     REAL NOT NULL,
  theta_o   REAL NOT NULL,
  phi_o     REAL NOT NULL,
  brdf      REAL NOT NULL,
  sigma     REAL NOT NULL,
  sigma_sys REAL NOT NULL,
  pixels    INTEGER NOT NULL,
  flags     INTEGER NOT NULL,
  x_mm      REAL NOT NULL,
  y_mm      REAL NOT NULL,
  u_px      REAL NOT NULL,
  v_px      REAL NOT NULL,
  FOREIGN KEY (run, target) REFERENCES targets(run, idx)
) STRICT;
CREATE INDEX samples_by_target ON samples(run, target);

CREATE TABLE events (
  id      INTEGER PRIMARY KEY,
  run     INTEGER REFERENCES runs(id),
  target  INTEGER,
  utc     TEXT NOT NULL,
  kind    TEXT NOT NULL,
  message TEXT NOT NULL
) STRICT;
CREATE INDEX events_by_run ON events(run);
)sql";

// Version 2: targets remember which batch added them (0: create_run; 1, 2, …: add_targets),
// so that an adaptive run's chosen targets are told from its pilot (docs/store.md). Existing
// targets are batch 0.
constexpr std::string_view kV2 = R"sql(
ALTER TABLE targets ADD COLUMN batch INTEGER NOT NULL DEFAULT 0 CHECK (batch >= 0);
)sql";

// Version 3: the reference measurements a run makes between its targets (the plan's
// dark_every and white_every, docs/plan.md): which, before which target, when, and what was
// measured (JSON). One per (run, kind, before_target), so a resumed run cannot store one twice.
constexpr std::string_view kV3 = R"sql(
CREATE TABLE reference_measurements (
  id            INTEGER PRIMARY KEY,
  run           INTEGER NOT NULL REFERENCES runs(id),
  kind          TEXT NOT NULL CHECK (kind IN ('dark', 'white')),
  before_target INTEGER NOT NULL CHECK (before_target >= 0),
  utc           TEXT NOT NULL,
  summary       TEXT NOT NULL,
  UNIQUE (run, kind, before_target)
) STRICT;
)sql";

constexpr std::array<Migration, 3> kMigrations = {{
    {1, "runs, targets, frames, samples, calibrations, events", kV1},
    {2, "targets.batch", kV2},
    {3, "reference_measurements", kV3},
}};
static_assert(kMigrations.size() == kSchemaVersion, "one migration per schema version");

}  // namespace

std::span<const Migration> migrations() {
  return kMigrations;
}

Result<int> inspect(const std::string& path, int busy_timeout_ms) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 0;  // created by the writer
  if (st.st_size == 0) return 0;
  auto db = sql::Database::open(path, SQLITE_OPEN_READONLY);
  if (!db) return tl::unexpected(std::move(db.error()));
  GONIO_TRY(db->exec(fmt::format("PRAGMA busy_timeout = {}", busy_timeout_ms)));
  auto app = db->query_int("PRAGMA application_id");
  if (!app)
    return make_error(app.error().code, "{}: not a gonio store ({})", path, app.error().message);
  auto version = db->query_int("PRAGMA user_version");
  if (!version) return tl::unexpected(std::move(version.error()));
  if (*app != kApplicationId) {
    auto tables = db->query_int("SELECT count(*) FROM sqlite_schema");
    if (!tables) return tl::unexpected(std::move(tables.error()));
    if (*app != 0 || *version != 0 || *tables != 0)
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: not a gonio store (application_id {:#x}, user_version {}, {} schema "
                        "objects); refusing to open it, nothing was written",
                        path, *app, *version, *tables);
    return 0;  // an empty SQLite database: version 0
  }
  if (*version > kSchemaVersion)
    return make_error(ErrorCode::kRefused,
                      "{}: written by a newer gonio (store schema version {}; this gonio {} "
                      "reads up to {}); refusing to open it, nothing was written",
                      path, *version, software_version(), kSchemaVersion);
  if (*version < 0)
    return make_error(ErrorCode::kInvalidArgument, "{}: store schema version {} is invalid", path,
                      *version);
  return static_cast<int>(*version);
}

Result<void> migrate(sql::Database& db, int from) {
  for (const Migration& m : kMigrations) {
    if (m.to_version <= from) continue;
    auto txn = sql::Transaction::begin(db);
    if (!txn) return tl::unexpected(std::move(txn.error()));
    // Read again under the write lock: another writer may have migrated meanwhile.
    auto now = db.query_int("PRAGMA user_version");
    if (!now) return tl::unexpected(std::move(now.error()));
    if (*now >= m.to_version) continue;
    if (*now != m.to_version - 1)
      return make_error(ErrorCode::kInternal, "{}: at schema version {}, cannot apply migration {}",
                        db.path(), *now, m.to_version);
    auto applied = db.exec(m.sql);
    if (!applied)
      return make_error(std::move(applied.error())
                            .with_context(fmt::format("migration to version {}", m.to_version)));
    GONIO_TRY(db.exec(fmt::format("PRAGMA application_id = {}", kApplicationId)));
    GONIO_TRY(db.exec(fmt::format("PRAGMA user_version = {}", m.to_version)));
    GONIO_TRY(txn->commit());
  }
  return {};
}

}  // namespace gonio::store::schema
