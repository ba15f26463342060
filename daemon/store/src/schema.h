// The store's schema (docs/store.md): its version in PRAGMA user_version, our mark in
// PRAGMA application_id, and the migrations that bring a file from any older version to
// kSchemaVersion, internal to gonio::store.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "gonio/common/error.h"
#include "sqlite_db.h"

namespace gonio::store::schema {

// "GNIO" in ASCII: PRAGMA application_id of a gonio store.
inline constexpr std::int64_t kApplicationId = 0x474E494F;

struct Migration {
  int to_version;  // applied to a file at to_version − 1
  std::string_view description;
  std::string_view sql;
};
// In order, one per version; migrations()[k].to_version == k + 1.
std::span<const Migration> migrations();

// What a file is, examined through a read-only connection (nothing is written): the
// schema version (0 for a missing or empty file). Refuses a file that is not a gonio store
// or whose version is newer than kSchemaVersion, naming the file and both versions.
// Waits up to `busy_timeout_ms` for a lock (another connection opening the WAL at the same
// moment answers SQLITE_BUSY_RECOVERY until it is done).
Result<int> inspect(const std::string& path, int busy_timeout_ms);

// Applies the migrations after `from`, each in its own transaction that also sets
// user_version, so a crash leaves the file at one version or the next.
Result<void> migrate(sql::Database& db, int from);

}  // namespace gonio::store::schema
