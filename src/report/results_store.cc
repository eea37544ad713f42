#include "report/results_store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <utility>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "ortholab_version.h"
#include "report/result.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr const char* kSchemaSql = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs(
  idx INTEGER PRIMARY KEY,
  id TEXT NOT NULL,
  status TEXT NOT NULL,
  message TEXT NOT NULL DEFAULT '',
  params TEXT NOT NULL,
  identity TEXT NOT NULL,
  result TEXT NOT NULL,
  timing TEXT NOT NULL DEFAULT '',
  folder INTEGER NOT NULL DEFAULT 0);
CREATE INDEX IF NOT EXISTS runs_id ON runs(id);
CREATE TABLE IF NOT EXISTS metric_values(
  idx INTEGER NOT NULL, key TEXT NOT NULL, value REAL,
  PRIMARY KEY(idx, key)) WITHOUT ROWID;
)sql";

constexpr const char* kRunColumns =
    "idx, id, status, message, params, identity, result, timing, folder";

std::string StorePath(const std::string& dir) {
  return (fs::path(dir) / kStoreFileName).string();
}

std::string Text(sqlite3_stmt* s, int column) {
  const unsigned char* t = sqlite3_column_text(s, column);
  return t == nullptr ? std::string()
                      : std::string(reinterpret_cast<const char*>(t),
                                    sqlite3_column_bytes(s, column));
}

StoredRun RowOf(sqlite3_stmt* s) {
  StoredRun r;
  r.index = sqlite3_column_int64(s, 0);
  r.id = Text(s, 1);
  r.status = Text(s, 2);
  r.message = Text(s, 3);
  r.params = Text(s, 4);
  r.identity = Text(s, 5);
  r.result = Text(s, 6);
  r.timing = Text(s, 7);
  r.folder = sqlite3_column_int(s, 8) != 0;
  return r;
}

// Every scalar under `metrics` by dotted key, as the summary flattens them:
// numbers, booleans as 0/1, null and strings as NULL (so the keys are the
// summary's columns).
void Flatten(const Json& j, const std::string& prefix,
             const std::function<void(const std::string&, const Json&)>& add) {
  if (!j.is_object()) return;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix + it.key();
    if (it->is_object()) {
      Flatten(*it, key + ".", add);
    } else if (it->is_primitive()) {
      add(key, *it);
    }
  }
}

}  // namespace

struct ResultsStore::Statements {
  sqlite3_stmt* put = nullptr;
  sqlite3_stmt* clear_metrics = nullptr;
  sqlite3_stmt* put_metric = nullptr;
  sqlite3_stmt* by_id = nullptr;
  sqlite3_stmt* by_index = nullptr;
  ~Statements() {
    for (sqlite3_stmt* s : {put, clear_metrics, put_metric, by_id, by_index})
      sqlite3_finalize(s);
  }
};

void ResultsStore::Fail(const std::string& what) const {
  throw WriteError(path_ + ": " + what + ": " +
                   (db_ != nullptr ? sqlite3_errmsg(db_) : "cannot open"));
}

void ResultsStore::Exec(const char* sql) const {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string m = message != nullptr ? message : "failed";
    sqlite3_free(message);
    throw WriteError(path_ + ": " + m);
  }
}

void ResultsStore::Close() {
  st_.reset();
  if (db_ != nullptr) {
    if (in_transaction_)
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    sqlite3_close_v2(db_);
  }
  db_ = nullptr;
  // After the database: closing any descriptor of the file drops the
  // process's POSIX locks on it, SQLite's included.
  if (lock_fd_ >= 0) ::close(lock_fd_);
  lock_fd_ = -1;
  in_transaction_ = false;
  pending_ = 0;
}

ResultsStore::~ResultsStore() { Close(); }

ResultsStore::ResultsStore(ResultsStore&& o) noexcept { *this = std::move(o); }

ResultsStore& ResultsStore::operator=(ResultsStore&& o) noexcept {
  if (this == &o) return *this;
  Close();
  path_ = std::move(o.path_);
  db_ = std::exchange(o.db_, nullptr);
  lock_fd_ = std::exchange(o.lock_fd_, -1);
  in_transaction_ = std::exchange(o.in_transaction_, false);
  pending_ = std::exchange(o.pending_, 0);
  st_ = std::move(o.st_);
  return *this;
}

bool ResultsStore::Exists(const std::string& dir) {
  std::error_code ec;
  return fs::is_regular_file(StorePath(dir), ec);
}

namespace {

// The value of meta `key`, nullopt when the table or the key is missing;
// throws `fail` (the store's Fail) when the file is not a database.
std::optional<std::string> MetaValue(sqlite3* db, const std::string& key,
                                     std::string* error) {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, "SELECT value FROM meta WHERE key = ?", -1, &s,
                         nullptr) != SQLITE_OK) {
    *error = sqlite3_errmsg(db);
    sqlite3_finalize(s);
    return std::nullopt;
  }
  sqlite3_bind_text(s, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  std::optional<std::string> v;
  if (sqlite3_step(s) == SQLITE_ROW) v = Text(s, 0);
  sqlite3_finalize(s);
  return v;
}

bool HasTable(sqlite3* db, const char* name, std::string* error) {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db,
                         "SELECT 1 FROM sqlite_master WHERE type = 'table' "
                         "AND name = ?",
                         -1, &s, nullptr) != SQLITE_OK) {
    *error = sqlite3_errmsg(db);
    sqlite3_finalize(s);
    return false;
  }
  sqlite3_bind_text(s, 1, name, -1, SQLITE_STATIC);
  const int rc = sqlite3_step(s);
  if (rc != SQLITE_ROW && rc != SQLITE_DONE) *error = sqlite3_errmsg(db);
  sqlite3_finalize(s);
  return rc == SQLITE_ROW;
}

std::string MetaText(const Json& v) {
  return v.is_string() ? v.get<std::string>() : v.dump();
}

}  // namespace

ResultsStore ResultsStore::OpenForWriting(const std::string& dir,
                                          const Json& meta, bool replace) {
  ResultsStore store;
  store.path_ = StorePath(dir);
  store.lock_fd_ =
      ::open(store.path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (store.lock_fd_ < 0)
    throw WriteError("cannot open " + store.path_ + ": " +
                     std::strerror(errno));
  if (::flock(store.lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EWOULDBLOCK)
      throw InputError("--out", "",
                       store.path_ +
                           " is being written by another sweep (one writer "
                           "per store: wait for it, or use another --out)");
    throw WriteError("cannot lock " + store.path_ + ": " +
                     std::strerror(errno));
  }
  if (sqlite3_open_v2(store.path_.c_str(), &store.db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK)
    store.Fail("cannot open");
  sqlite3_busy_timeout(store.db_, 10000);
  std::string error;
  const bool has_meta = HasTable(store.db_, "meta", &error);
  if (!error.empty())
    throw InputError(
        store.path_, "",
        "not a results store (" + error + "): remove it, or use another --out");
  if (has_meta) {
    const auto schema = MetaValue(store.db_, "store_schema", &error);
    const auto plan = MetaValue(store.db_, "plan_identity", &error);
    const std::string want_plan =
        MetaText(meta.value("plan_identity", Json("")));
    std::string clash;
    if (schema != std::to_string(kStoreSchema))
      clash = "of store_schema " + schema.value_or("(none)") + ", not " +
              std::to_string(kStoreSchema);
    else if (plan.value_or("") != want_plan)
      clash = "of another plan (plan_identity " + plan.value_or("") + ")";
    if (!clash.empty() && !replace)
      throw InputError("--out", "",
                       store.path_ + " is a results store " + clash +
                           ": use another --out, or --force to replace it");
    if (!clash.empty())
      store.Exec(
          "DROP TABLE IF EXISTS meta; DROP TABLE IF EXISTS runs; "
          "DROP TABLE IF EXISTS metric_values;");
  }
  store.Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;");
  store.Exec(kSchemaSql);
  Json all = meta.is_object() ? meta : Json::object();
  all["store_schema"] = std::to_string(kStoreSchema);
  all["result_schema"] = std::to_string(kResultSchemaVersion);
  if (!all.contains("ortholab_version"))
    all["ortholab_version"] = ORTHOLAB_VERSION;
  store.Exec("BEGIN IMMEDIATE");
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(store.db_,
                         "INSERT OR REPLACE INTO meta(key, value) VALUES(?, ?)",
                         -1, &s, nullptr) != SQLITE_OK)
    store.Fail("cannot write meta");
  for (auto it = all.begin(); it != all.end(); ++it) {
    const std::string v = MetaText(*it);
    sqlite3_bind_text(s, 1, it.key().c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 2, v.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(s) != SQLITE_DONE) {
      sqlite3_finalize(s);
      store.Fail("cannot write meta");
    }
    sqlite3_reset(s);
  }
  sqlite3_finalize(s);
  store.Exec("COMMIT");
  store.st_ = std::make_unique<Statements>();
  auto prepare = [&](const std::string& sql, sqlite3_stmt** out) {
    if (sqlite3_prepare_v3(store.db_, sql.c_str(), -1,
                           SQLITE_PREPARE_PERSISTENT, out,
                           nullptr) != SQLITE_OK)
      store.Fail("cannot prepare");
  };
  prepare(std::string("INSERT OR REPLACE INTO runs(") + kRunColumns +
              ") VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?)",
          &store.st_->put);
  prepare("DELETE FROM metric_values WHERE idx = ?", &store.st_->clear_metrics);
  prepare(
      "INSERT OR REPLACE INTO metric_values(idx, key, value) "
      "VALUES(?, ?, ?)",
      &store.st_->put_metric);
  return store;
}

ResultsStore ResultsStore::OpenReadOnly(const std::string& dir) {
  ResultsStore store;
  store.path_ = StorePath(dir);
  if (!Exists(dir))
    throw InputError(store.path_, "", "no results store (results.sqlite)");
  if (sqlite3_open_v2(store.path_.c_str(), &store.db_,
                      SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK)
    throw InputError(store.path_, "",
                     std::string("cannot open the results store: ") +
                         sqlite3_errmsg(store.db_));
  sqlite3_busy_timeout(store.db_, 10000);
  std::string error;
  const bool has_meta = HasTable(store.db_, "meta", &error);
  const auto schema =
      has_meta ? MetaValue(store.db_, "store_schema", &error) : std::nullopt;
  if (!error.empty() || !has_meta || !HasTable(store.db_, "runs", &error))
    throw InputError(store.path_, "",
                     "not a results store" +
                         (error.empty() ? std::string() : " (" + error + ")"));
  if (schema != std::to_string(kStoreSchema))
    throw InputError(store.path_, "meta.store_schema",
                     "expected store_schema " + std::to_string(kStoreSchema) +
                         ", got " + schema.value_or("none") +
                         " (written by another version of ortholab)");
  return store;
}

void ResultsStore::Put(const StoredRun& run, const Json* parsed) {
  ORTHOLAB_CHECK(st_ != nullptr, "Put on a read-only store");
  if (!in_transaction_) {
    Exec("BEGIN IMMEDIATE");
    in_transaction_ = true;
  }
  sqlite3_stmt* s = st_->put;
  sqlite3_bind_int64(s, 1, run.index);
  sqlite3_bind_text(s, 2, run.id.data(), static_cast<int>(run.id.size()),
                    SQLITE_STATIC);
  sqlite3_bind_text(s, 3, run.status.data(),
                    static_cast<int>(run.status.size()), SQLITE_STATIC);
  sqlite3_bind_text(s, 4, run.message.data(),
                    static_cast<int>(run.message.size()), SQLITE_STATIC);
  sqlite3_bind_text(s, 5, run.params.data(),
                    static_cast<int>(run.params.size()), SQLITE_STATIC);
  sqlite3_bind_text(s, 6, run.identity.data(),
                    static_cast<int>(run.identity.size()), SQLITE_STATIC);
  sqlite3_bind_text(s, 7, run.result.data(),
                    static_cast<int>(run.result.size()), SQLITE_STATIC);
  sqlite3_bind_text(s, 8, run.timing.data(),
                    static_cast<int>(run.timing.size()), SQLITE_STATIC);
  sqlite3_bind_int(s, 9, run.folder ? 1 : 0);
  const int rc = sqlite3_step(s);
  sqlite3_reset(s);
  if (rc != SQLITE_DONE) Fail("cannot write variant " + run.id);
  sqlite3_bind_int64(st_->clear_metrics, 1, run.index);
  const int rc_clear = sqlite3_step(st_->clear_metrics);
  sqlite3_reset(st_->clear_metrics);
  if (rc_clear != SQLITE_DONE) Fail("cannot write variant " + run.id);
  Json own;
  if (parsed == nullptr) {
    own = Json::parse(run.result, nullptr, false);
    parsed = &own;
  }
  if (parsed->is_object()) {
    if (auto m = parsed->find("metrics"); m != parsed->end()) {
      Flatten(*m, "", [&](const std::string& key, const Json& v) {
        sqlite3_stmt* p = st_->put_metric;
        sqlite3_bind_int64(p, 1, run.index);
        sqlite3_bind_text(p, 2, key.data(), static_cast<int>(key.size()),
                          SQLITE_STATIC);
        if (!v.is_number() && !v.is_boolean())
          sqlite3_bind_null(p, 3);
        else
          sqlite3_bind_double(
              p, 3,
              v.is_boolean() ? (v.get<bool>() ? 1.0 : 0.0) : v.get<double>());
        const int r = sqlite3_step(p);
        sqlite3_reset(p);
        if (r != SQLITE_DONE) Fail("cannot write variant " + run.id);
      });
    }
  }
  ++pending_;
}

void ResultsStore::Commit() {
  if (!in_transaction_) return;
  Exec("COMMIT");
  in_transaction_ = false;
  pending_ = 0;
}

namespace {

std::optional<StoredRun> FindOne(sqlite3* db, const std::string& where,
                                 const std::function<void(sqlite3_stmt*)>& bind,
                                 const std::string& path) {
  sqlite3_stmt* s = nullptr;
  const std::string sql = std::string("SELECT ") + kRunColumns +
                          " FROM runs WHERE " + where + " ORDER BY idx LIMIT 1";
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    const std::string m = sqlite3_errmsg(db);
    sqlite3_finalize(s);
    throw InputError(path, "", "cannot read the results store: " + m);
  }
  bind(s);
  std::optional<StoredRun> r;
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_ROW) r = RowOf(s);
  const std::string m = sqlite3_errmsg(db);
  sqlite3_finalize(s);
  if (rc != SQLITE_ROW && rc != SQLITE_DONE)
    throw InputError(path, "", "cannot read the results store: " + m);
  return r;
}

}  // namespace

std::optional<StoredRun> ResultsStore::FindById(const std::string& id) const {
  return FindOne(
      db_, "id = ?",
      [&](sqlite3_stmt* s) {
        sqlite3_bind_text(s, 1, id.data(), static_cast<int>(id.size()),
                          SQLITE_STATIC);
      },
      path_);
}

std::optional<StoredRun> ResultsStore::FindByIndex(int64_t index) const {
  return FindOne(
      db_, "idx = ?", [&](sqlite3_stmt* s) { sqlite3_bind_int64(s, 1, index); },
      path_);
}

namespace {

// Runs `sql` (no parameters) and calls `row` on each row it returns.
void StepRows(sqlite3* db, const std::string& path, const std::string& sql,
              const std::function<void(sqlite3_stmt*)>& row) {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    const std::string m = sqlite3_errmsg(db);
    sqlite3_finalize(s);
    throw InputError(path, "", "cannot read the results store: " + m);
  }
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> guard(s,
                                                              sqlite3_finalize);
  int rc;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) row(s);
  if (rc != SQLITE_DONE)
    throw InputError(
        path, "",
        std::string("cannot read the results store: ") + sqlite3_errmsg(db));
}

}  // namespace

void ResultsStore::ForEach(
    const std::function<void(const StoredRun&)>& each) const {
  StepRows(db_, path_,
           std::string("SELECT ") + kRunColumns + " FROM runs ORDER BY idx",
           [&](sqlite3_stmt* s) { each(RowOf(s)); });
}

void ResultsStore::ForEachIndex(
    const std::function<void(int64_t)>& each) const {
  StepRows(db_, path_, "SELECT idx FROM runs ORDER BY idx",
           [&](sqlite3_stmt* s) { each(sqlite3_column_int64(s, 0)); });
}

int64_t ResultsStore::Count() const {
  sqlite3_stmt* s = nullptr;
  int64_t n = 0;
  if (sqlite3_prepare_v2(db_, "SELECT COUNT(*) FROM runs", -1, &s, nullptr) ==
          SQLITE_OK &&
      sqlite3_step(s) == SQLITE_ROW)
    n = sqlite3_column_int64(s, 0);
  sqlite3_finalize(s);
  return n;
}

std::vector<std::string> ResultsStore::MetricKeys() const {
  std::vector<std::string> keys;
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db_,
                         "SELECT DISTINCT key FROM metric_values ORDER BY key",
                         -1, &s, nullptr) != SQLITE_OK) {
    const std::string m = sqlite3_errmsg(db_);
    sqlite3_finalize(s);
    throw InputError(path_, "", "cannot read the results store: " + m);
  }
  while (sqlite3_step(s) == SQLITE_ROW) keys.push_back(Text(s, 0));
  sqlite3_finalize(s);
  return keys;
}

std::map<std::string, std::string> ResultsStore::Meta() const {
  std::map<std::string, std::string> m;
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT key, value FROM meta", -1, &s, nullptr) ==
      SQLITE_OK) {
    while (sqlite3_step(s) == SQLITE_ROW) m[Text(s, 0)] = Text(s, 1);
  }
  sqlite3_finalize(s);
  return m;
}

}  // namespace ortholab
