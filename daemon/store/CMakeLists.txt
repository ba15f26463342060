# gonio::store: the durable store under the run engine (docs/store.md) — SQLite (WAL,
# synchronous=FULL) for runs, targets, frames and samples, raw frames as 16-bit PNG files
# made durable before the one transaction per target that references them.
gonio_add_library(store
  SOURCES
    src/frame_files.cc
    src/records.cc
    src/schema.cc
    src/sqlite_db.cc
    src/store_commit.cc
    src/store_open.cc
    src/store_queries.cc
    src/store_targets.cc
  PUBLIC_DEPS gonio::common gonio::kinematics gonio::brdf
  PRIVATE_DEPS PkgConfig::SQLITE3 nlohmann_json::nlohmann_json
               spdlog::spdlog)
target_compile_definitions(gonio_store PRIVATE GONIO_VERSION="${PROJECT_VERSION}")
