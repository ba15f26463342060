// The store's file: created at the current schema version in WAL mode, an empty (v0) file
// migrated, a newer or foreign file refused without a byte written, one writer at a time.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "gonio/store/store.h"
#include "store_fixture.h"
#include "test_env.h"

namespace gonio::store {
namespace {

using gonio::testing::read_file;
using gonio::testing::TempDir;
using gonio::testing::write_file;
using ::testing::HasSubstr;

// Runs SQL on a file through SQLite directly, as another program would.
std::string sqlite_query(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  std::string out;
  char* err = nullptr;
  const int rc = sqlite3_exec(
      db, sql.c_str(),
      [](void* o, int n, char** values, char**) {
        for (int i = 0; i < n; ++i)
          *static_cast<std::string*>(o) +=
              (values[i] != nullptr ? values[i] : "NULL") + std::string(i + 1 < n ? "|" : "\n");
        return 0;
      },
      &out, &err);
  EXPECT_EQ(rc, SQLITE_OK) << (err != nullptr ? err : "") << " in " << sql;
  sqlite3_free(err);
  sqlite3_close(db);
  return out;
}

TEST(StoreSchema, ANewStoreIsAtTheCurrentVersionInWalMode) {
  TempDir dir;
  const std::string path = dir.file("store.db");
  {
    auto s = Store::open(path, testing::test_options());
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_TRUE(std::filesystem::is_directory(path + "-frames"));
  }
  EXPECT_EQ(sqlite_query(path, "PRAGMA user_version"), std::to_string(kSchemaVersion) + "\n");
  EXPECT_EQ(sqlite_query(path, "PRAGMA application_id"), std::to_string(0x474E494F) + "\n");
  EXPECT_EQ(sqlite_query(path, "PRAGMA journal_mode"), "wal\n");
  EXPECT_EQ(sqlite_query(path,
                         "SELECT group_concat(name, ',') FROM (SELECT name FROM "
                         "sqlite_schema WHERE type = 'table' ORDER BY name)"),
            "calibrations,events,frames,reference_measurements,runs,samples,targets\n");
}

TEST(StoreSchema, AnEmptyFileAndAnEmptyDatabaseAreMigrated) {
  TempDir dir;
  write_file(dir.file("empty.db"), "");  // version 0: zero bytes
  sqlite_query(dir.file("v0.db"), "PRAGMA user_version = 0; VACUUM");
  for (const char* name : {"empty.db", "v0.db"}) {
    auto s = Store::open(dir.file(name), testing::test_options());
    ASSERT_TRUE(s) << name << ": " << s.error().message;
    auto run = s->create_run(testing::make_run_spec(3));
    ASSERT_TRUE(run) << run.error().message;
    EXPECT_EQ(s->run(*run)->targets, 3);
    s = tl::unexpected(Error{});  // closes it
    EXPECT_EQ(sqlite_query(dir.file(name), "PRAGMA user_version"),
              std::to_string(kSchemaVersion) + "\n")
        << name;
  }
}

TEST(StoreSchema, ANewerSchemaIsRefusedAndTheFileIsUnchanged) {
  TempDir dir;
  const std::string path = dir.file("future.db");
  {
    auto s = Store::open(path, testing::test_options());
    ASSERT_TRUE(s);
    ASSERT_TRUE(s->create_run(testing::make_run_spec(2)));
  }
  // A later gonio migrated it to version 7 and switched back to a rollback journal, so that
  // the whole store is the one file.
  sqlite_query(path, "PRAGMA user_version = 7; PRAGMA journal_mode = DELETE");
  ASSERT_FALSE(std::filesystem::exists(path + "-wal"));
  const std::string before = read_file(path);
  const auto mtime = std::filesystem::last_write_time(path);
  ASSERT_GT(before.size(), 4096u);
  for (bool read_only : {false, true}) {
    StoreOptions o = testing::test_options();
    o.read_only = read_only;
    auto s = Store::open(path, o);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kRefused);
    EXPECT_THAT(s.error().message, HasSubstr(path));
    EXPECT_THAT(s.error().message, HasSubstr("store schema version 7"));
    EXPECT_THAT(s.error().message, HasSubstr("reads up to " + std::to_string(kSchemaVersion)));
    EXPECT_THAT(s.error().message, HasSubstr("nothing was written"));
  }
  EXPECT_EQ(read_file(path), before);
  EXPECT_EQ(std::filesystem::last_write_time(path), mtime);
  EXPECT_EQ(sqlite_query(path, "PRAGMA journal_mode"), "delete\n");  // not switched to WAL
}

TEST(StoreSchema, AForeignFileIsRefused) {
  TempDir dir;
  sqlite_query(dir.file("other.db"), "CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (1)");
  const std::string before = read_file(dir.file("other.db"));
  auto s = Store::open(dir.file("other.db"), testing::test_options());
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("other.db: not a gonio store"));
  EXPECT_THAT(s.error().message, HasSubstr("1 schema objects"));
  EXPECT_EQ(read_file(dir.file("other.db")), before);

  write_file(dir.file("text.db"), std::string(8192, 'x'));
  s = Store::open(dir.file("text.db"), testing::test_options());
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("text.db: not a gonio store"));
  EXPECT_THAT(s.error().message, HasSubstr("file is not a database"));
  EXPECT_EQ(read_file(dir.file("text.db")), std::string(8192, 'x'));
}

TEST(StoreSchema, OneWriterAtATimeAndReadersBeside) {
  TempDir dir;
  const std::string path = dir.file("store.db");
  auto writer = Store::open(path, testing::test_options());
  ASSERT_TRUE(writer);
  auto run = writer->create_run(testing::make_run_spec(2));
  ASSERT_TRUE(run);
  auto second = Store::open(path, testing::test_options());
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, ErrorCode::kRefused);
  EXPECT_THAT(second.error().message, HasSubstr("another writer has this store open"));

  StoreOptions ro = testing::test_options();
  ro.read_only = true;
  auto reader = Store::open(path, ro);
  ASSERT_TRUE(reader) << reader.error().message;
  EXPECT_EQ(reader->run(*run)->targets, 2);
  auto refused = reader->create_run(testing::make_run_spec(1));
  ASSERT_FALSE(refused);
  EXPECT_THAT(refused.error().message, HasSubstr("open read-only"));

  writer = tl::unexpected(Error{});  // the writer closes; the next one may open
  EXPECT_TRUE(Store::open(path, testing::test_options()));
  // A reader does not create a missing store.
  auto none = Store::open(dir.file("absent.db"), ro);
  ASSERT_FALSE(none);
  EXPECT_THAT(none.error().message, HasSubstr("absent.db: no such store"));
  EXPECT_FALSE(std::filesystem::exists(dir.file("absent.db")));
}

// Readers that open at the same moment, with no connection holding the WAL index open (the
// API server opens one per request; a burst of exports does this): the first recovers the
// WAL index, the others wait for it (SQLITE_BUSY_RECOVERY) within the busy timeout instead of
// failing. Twenty rounds of eight at once, every open must succeed.
TEST(StoreSchema, ReadersOpeningAtOnceWaitForEachOther) {
  TempDir dir;
  const std::string path = dir.file("store.db");
  {
    auto writer = Store::open(path, testing::test_options());
    ASSERT_TRUE(writer);
    ASSERT_TRUE(writer->create_run(testing::make_run_spec(2)));
  }
  StoreOptions ro = testing::test_options();
  ro.read_only = true;
  int failures = 0;
  std::string first_failure;
  std::mutex mutex;
  for (int round = 0; round < 20; ++round) {
    std::vector<std::thread> readers;
    std::atomic<int> ready{0};
    for (int k = 0; k < 8; ++k) {
      readers.emplace_back([&] {
        ++ready;
        while (ready.load() < 8)
          std::this_thread::yield();
        auto reader = Store::open(path, ro);
        std::string why;
        if (!reader) {
          why = reader.error().message;
        } else if (auto runs = reader->runs(); !runs) {
          why = runs.error().message;
        }
        if (!why.empty()) {
          std::lock_guard lock(mutex);
          if (failures++ == 0) first_failure = why;
        }
      });
    }
    for (std::thread& t : readers)
      t.join();
  }
  EXPECT_EQ(failures, 0) << first_failure;
}

}  // namespace
}  // namespace gonio::store
