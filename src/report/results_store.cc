#include "report/results_store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <set>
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
CREATE TABLE IF NOT EXISTS dicts(field TEXT PRIMARY KEY, data BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS runs(
  idx INTEGER PRIMARY KEY,
  id TEXT NOT NULL,
  status TEXT NOT NULL,
  message TEXT NOT NULL DEFAULT '',
  params TEXT NOT NULL,
  identity BLOB,
  result BLOB,
  timing BLOB,
  folder INTEGER NOT NULL DEFAULT 0,
  mset INTEGER,
  sum INTEGER NOT NULL);
CREATE INDEX IF NOT EXISTS runs_id ON runs(id);
CREATE TABLE IF NOT EXISTS metric_names(
  name_id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, usual REAL);
CREATE TABLE IF NOT EXISTS metric_sets(
  set_id INTEGER NOT NULL, rank INTEGER NOT NULL, name_id INTEGER NOT NULL,
  PRIMARY KEY(set_id, rank)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS metric_deltas(
  idx INTEGER NOT NULL, name_id INTEGER NOT NULL, value REAL,
  PRIMARY KEY(idx, name_id)) WITHOUT ROWID;
)sql";

constexpr const char* kDropSql =
    "DROP TABLE IF EXISTS meta; DROP TABLE IF EXISTS dicts; "
    "DROP TABLE IF EXISTS runs; DROP TABLE IF EXISTS metric_values; "
    "DROP TABLE IF EXISTS metric_names; DROP TABLE IF EXISTS metric_sets; "
    "DROP TABLE IF EXISTS metric_deltas;";

constexpr const char* kRunColumns =
    "idx, id, status, message, params, identity, result, timing, folder, "
    "mset, sum";

// The compressed fields, in the order of their dictionaries' ids.
constexpr const char* kFields[] = {"identity", "result", "timing"};
constexpr int kIdentity = 0, kResult = 1, kTiming = 2;
// Level 9: on the spring sweep's results 5 % smaller than level 6 (113 B
// against 119 B a result) for 8-15 % more of the parent's compression CPU
// (docs/PERFORMANCE.md, "Sweeps of a million variants: bytes on disk").
constexpr int kDeflateLevel = 9;

std::string StorePath(const std::string& dir) {
  return (fs::path(dir) / kStoreFileName).string();
}

std::string Text(sqlite3_stmt* s, int column) {
  const unsigned char* t = sqlite3_column_text(s, column);
  return t == nullptr ? std::string()
                      : std::string(reinterpret_cast<const char*>(t),
                                    sqlite3_column_bytes(s, column));
}

// A column's bytes as stored (blob or text; NULL: nullopt).
std::optional<std::string> Bytes(sqlite3_stmt* s, int column) {
  if (sqlite3_column_type(s, column) == SQLITE_NULL) return std::nullopt;
  const void* b = sqlite3_column_blob(s, column);
  const int n = sqlite3_column_bytes(s, column);
  return b == nullptr
             ? std::string()
             : std::string(static_cast<const char*>(b), static_cast<size_t>(n));
}

// -0.0 reads back from SQLite as 0.0 (an integral REAL is stored as an
// integer): compare and checksum values as they read back.
double Canonical(double v) { return v == 0.0 ? 0.0 : v; }

bool SameValue(const std::optional<double>& a, const std::optional<double>& b) {
  if (a.has_value() != b.has_value()) return false;
  if (!a) return true;
  const double x = Canonical(*a), y = Canonical(*b);
  return std::memcmp(&x, &y, sizeof x) == 0;
}

void HashInt(Fnv1a64* h, int64_t v) {
  unsigned char b[8];
  for (int i = 0; i < 8; ++i) b[i] = static_cast<unsigned char>(v >> (8 * i));
  h->Update(reinterpret_cast<const char*>(b), 8);
}

void HashBytes(Fnv1a64* h, const std::optional<std::string>& bytes) {
  HashInt(h, bytes ? static_cast<int64_t>(bytes->size()) : -1);
  if (bytes) h->Update(*bytes);
}

void HashValue(Fnv1a64* h, const std::optional<double>& v) {
  if (!v) return HashInt(h, -1);
  const double c = Canonical(*v);
  int64_t bits;
  std::memcpy(&bits, &c, sizeof bits);
  HashInt(h, 1);
  HashInt(h, bits);
}

}  // namespace

// Raw deflate (RFC 1951) against a preset dictionary, one stream of each
// kind reused (reset) for every field.
class StoreCodec {
 public:
  StoreCodec() {
    if (deflateInit2(&def_, kDeflateLevel, Z_DEFLATED, -15, 8,
                     Z_DEFAULT_STRATEGY) != Z_OK ||
        inflateInit2(&inf_, -15) != Z_OK)
      throw std::runtime_error("zlib: cannot initialise");
  }
  ~StoreCodec() {
    deflateEnd(&def_);
    inflateEnd(&inf_);
  }
  StoreCodec(const StoreCodec&) = delete;
  StoreCodec& operator=(const StoreCodec&) = delete;

  std::string Deflate(const std::string& dict, const std::string& text) {
    deflateReset(&def_);
    deflateSetDictionary(&def_, reinterpret_cast<const Bytef*>(dict.data()),
                         static_cast<uInt>(dict.size()));
    std::string out(deflateBound(&def_, text.size()), '\0');
    def_.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(text.data()));
    def_.avail_in = static_cast<uInt>(text.size());
    def_.next_out = reinterpret_cast<Bytef*>(out.data());
    def_.avail_out = static_cast<uInt>(out.size());
    if (deflate(&def_, Z_FINISH) != Z_STREAM_END)
      throw std::runtime_error("zlib: cannot compress a row");
    out.resize(out.size() - def_.avail_out);
    return out;
  }

  // False for bytes that are not a deflate stream of that dictionary.
  bool Inflate(const std::string& dict, const std::string& data,
               std::string* text) {
    inflateReset(&inf_);
    if (inflateSetDictionary(&inf_, reinterpret_cast<const Bytef*>(dict.data()),
                             static_cast<uInt>(dict.size())) != Z_OK)
      return false;
    inf_.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
    inf_.avail_in = static_cast<uInt>(data.size());
    text->clear();
    char buffer[16384];
    for (;;) {
      inf_.next_out = reinterpret_cast<Bytef*>(buffer);
      inf_.avail_out = sizeof buffer;
      const int rc = inflate(&inf_, Z_NO_FLUSH);
      text->append(buffer, sizeof buffer - inf_.avail_out);
      if (rc == Z_STREAM_END) return inf_.avail_in == 0;
      if (rc != Z_OK) return false;
    }
  }

 private:
  z_stream def_{};
  z_stream inf_{};
};

std::string StoreDeflate(const std::string& dict, const std::string& text) {
  return StoreCodec().Deflate(dict, text);
}

namespace {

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

// What a store holds beside its rows, kept in memory: the fields'
// dictionaries, the interned metric names with their usual values and the
// metric sets; and the writer's statements.
struct ResultsStore::Statements {
  sqlite3_stmt* put = nullptr;
  sqlite3_stmt* clear_deltas = nullptr;
  sqlite3_stmt* put_delta = nullptr;
  sqlite3_stmt* put_name = nullptr;
  sqlite3_stmt* put_set = nullptr;
  sqlite3_stmt* put_dict = nullptr;
  sqlite3_stmt* put_meta = nullptr;
  ~Statements() {
    for (sqlite3_stmt* s :
         {put, clear_deltas, put_delta, put_name, put_set, put_dict, put_meta})
      sqlite3_finalize(s);
  }
  StoreCodec codec;
  std::optional<std::string> dicts[3];
  struct Name {
    std::string name;
    std::optional<double> usual;
  };
  std::vector<Name> names;  // by name_id
  std::map<std::string, int64_t> name_ids;
  std::map<std::vector<int64_t>, int64_t> sets;  // name ids in rank order
  std::vector<std::vector<int64_t>> set_names;   // by set_id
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

std::optional<double> Real(sqlite3_stmt* s, int column) {
  if (sqlite3_column_type(s, column) == SQLITE_NULL) return std::nullopt;
  return sqlite3_column_double(s, column);
}

}  // namespace

void ResultsStore::LoadShared() {
  st_->names.clear();
  st_->name_ids.clear();
  st_->sets.clear();
  st_->set_names.clear();
  for (auto& d : st_->dicts) d.reset();
  StepRows(db_, path_, "SELECT field, data FROM dicts", [&](sqlite3_stmt* s) {
    const std::string field = Text(s, 0);
    for (int f = 0; f < 3; ++f)
      if (field == kFields[f]) st_->dicts[f] = Bytes(s, 1).value_or("");
  });
  StepRows(db_, path_,
           "SELECT name_id, name, usual FROM metric_names ORDER BY name_id",
           [&](sqlite3_stmt* s) {
             const int64_t id = sqlite3_column_int64(s, 0);
             if (id != static_cast<int64_t>(st_->names.size()))
               throw InputError(path_, "metric_names",
                                "expected name ids 0, 1, ... (edited?)");
             st_->names.push_back({Text(s, 1), Real(s, 2)});
             st_->name_ids[Text(s, 1)] = id;
           });
  StepRows(db_, path_,
           "SELECT set_id, rank, name_id FROM metric_sets ORDER BY set_id, "
           "rank",
           [&](sqlite3_stmt* s) {
             const int64_t set = sqlite3_column_int64(s, 0);
             const int64_t name = sqlite3_column_int64(s, 2);
             if (set < 0 || set > static_cast<int64_t>(st_->set_names.size()) ||
                 name < 0 || name >= static_cast<int64_t>(st_->names.size()))
               throw InputError(path_, "metric_sets",
                                "expected set ids 0, 1, ... of known names "
                                "(edited?)");
             if (set == static_cast<int64_t>(st_->set_names.size()))
               st_->set_names.emplace_back();
             st_->set_names[static_cast<size_t>(set)].push_back(name);
           });
  for (size_t k = 0; k < st_->set_names.size(); ++k)
    st_->sets[st_->set_names[k]] = static_cast<int64_t>(k);
}

std::string ResultsStore::SharedChecksum() const {
  Fnv1a64 h;
  for (int f = 0; f < 3; ++f) HashBytes(&h, st_->dicts[f]);
  for (const auto& n : st_->names) {
    h.Update(n.name);
    HashValue(&h, n.usual);
  }
  for (const auto& set : st_->set_names) {
    HashInt(&h, static_cast<int64_t>(set.size()));
    for (int64_t id : set) HashInt(&h, id);
  }
  return h.Hex();
}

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
    if (!clash.empty()) store.Exec(kDropSql);
  }
  store.Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;");
  store.Exec(kSchemaSql);
  Json all = meta.is_object() ? meta : Json::object();
  all["store_schema"] = std::to_string(kStoreSchema);
  all["result_schema"] = std::to_string(kResultSchemaVersion);
  if (!all.contains("ortholab_version"))
    all["ortholab_version"] = ORTHOLAB_VERSION;
  store.st_ = std::make_unique<Statements>();
  auto prepare = [&](const std::string& sql, sqlite3_stmt** out) {
    if (sqlite3_prepare_v3(store.db_, sql.c_str(), -1,
                           SQLITE_PREPARE_PERSISTENT, out,
                           nullptr) != SQLITE_OK)
      store.Fail("cannot prepare");
  };
  prepare(std::string("INSERT OR REPLACE INTO runs(") + kRunColumns +
              ") VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
          &store.st_->put);
  prepare("DELETE FROM metric_deltas WHERE idx = ?", &store.st_->clear_deltas);
  prepare("INSERT INTO metric_deltas(idx, name_id, value) VALUES(?, ?, ?)",
          &store.st_->put_delta);
  prepare("INSERT INTO metric_names(name_id, name, usual) VALUES(?, ?, ?)",
          &store.st_->put_name);
  prepare("INSERT INTO metric_sets(set_id, rank, name_id) VALUES(?, ?, ?)",
          &store.st_->put_set);
  prepare("INSERT OR REPLACE INTO dicts(field, data) VALUES(?, ?)",
          &store.st_->put_dict);
  prepare("INSERT OR REPLACE INTO meta(key, value) VALUES(?, ?)",
          &store.st_->put_meta);
  store.Exec("BEGIN IMMEDIATE");
  for (auto it = all.begin(); it != all.end(); ++it)
    store.PutMeta(it.key(), MetaText(*it));
  store.Exec("COMMIT");
  store.LoadShared();
  return store;
}

void ResultsStore::PutMeta(const std::string& key, const std::string& value) {
  sqlite3_stmt* s = st_->put_meta;
  sqlite3_bind_text(s, 1, key.data(), static_cast<int>(key.size()),
                    SQLITE_STATIC);
  sqlite3_bind_text(s, 2, value.data(), static_cast<int>(value.size()),
                    SQLITE_STATIC);
  const int rc = sqlite3_step(s);
  sqlite3_reset(s);
  if (rc != SQLITE_DONE) Fail("cannot write meta");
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
                         " (written by another version of ortholab: run the "
                         "sweep again with --force to rewrite it)");
  store.st_ = std::make_unique<Statements>();
  store.LoadShared();
  return store;
}

std::optional<std::string> ResultsStore::EncodeField(int field,
                                                     const std::string& text) {
  if (text.empty()) return std::nullopt;
  std::optional<std::string>& dict = st_->dicts[field];
  if (!dict) {
    // The first value of a field is its dictionary (kept once, in dicts).
    dict = text;
    sqlite3_stmt* s = st_->put_dict;
    sqlite3_bind_text(s, 1, kFields[field], -1, SQLITE_STATIC);
    sqlite3_bind_blob(s, 2, text.data(), static_cast<int>(text.size()),
                      SQLITE_STATIC);
    const int rc = sqlite3_step(s);
    sqlite3_reset(s);
    if (rc != SQLITE_DONE) Fail("cannot write the dictionaries");
    shared_changed_ = true;
  }
  if (text == *dict) return std::string();
  return st_->codec.Deflate(*dict, text);
}

std::string ResultsStore::DecodeField(
    const std::string& field, const std::optional<std::string>& bytes) const {
  int f = -1;
  for (int k = 0; k < 3; ++k)
    if (field == kFields[k]) f = k;
  ORTHOLAB_CHECK(f >= 0, "no such stored field");
  std::string text;
  if (!DecodeInto(f, bytes, &text))
    throw InputError(path_, "runs." + field,
                     "cannot decompress a row (edited or damaged?)");
  return text;
}

bool ResultsStore::DecodeInto(int field, const std::optional<std::string>& b,
                              std::string* text) const {
  if (!b) {
    text->clear();
    return true;
  }
  const std::optional<std::string>& dict = st_->dicts[field];
  if (!dict) return false;
  if (b->empty()) {
    *text = *dict;
    return true;
  }
  return st_->codec.Inflate(*dict, *b, text);
}

namespace {

// The scalars under `metrics`, flattened, by key (the last of a repeated
// key wins).
std::map<std::string, std::optional<double>> FlatMetrics(const Json& result) {
  std::map<std::string, std::optional<double>> out;
  if (!result.is_object()) return out;
  auto m = result.find("metrics");
  if (m == result.end()) return out;
  Flatten(*m, "", [&](const std::string& key, const Json& v) {
    if (v.is_boolean())
      out[key] = v.get<bool>() ? 1.0 : 0.0;
    else if (v.is_number())
      out[key] = v.get<double>();
    else
      out[key] = std::nullopt;
  });
  return out;
}

}  // namespace

struct StoreRowBytes {
  int64_t index = 0;
  std::string id, status, message, params;
  std::optional<std::string> identity, result, timing;
  int64_t folder = 0;
  std::optional<int64_t> mset;
  std::vector<std::pair<int64_t, std::optional<double>>> deltas;
};

namespace {

uint64_t RowChecksum(const StoreRowBytes& r) {
  Fnv1a64 h;
  HashInt(&h, r.index);
  for (const std::string* t : {&r.id, &r.status, &r.message, &r.params})
    HashBytes(&h, *t);
  for (const auto* b : {&r.identity, &r.result, &r.timing}) HashBytes(&h, *b);
  HashInt(&h, r.folder);
  HashInt(&h, r.mset.value_or(-1));
  for (const auto& [name, value] : r.deltas) {
    HashInt(&h, name);
    HashValue(&h, value);
  }
  return h.value();
}

void BindBytes(sqlite3_stmt* s, int column,
               const std::optional<std::string>& b) {
  if (!b)
    sqlite3_bind_null(s, column);
  else
    sqlite3_bind_blob(s, column, b->data(), static_cast<int>(b->size()),
                      SQLITE_STATIC);
}

void BindText(sqlite3_stmt* s, int column, const std::string& t) {
  sqlite3_bind_text(s, column, t.data(), static_cast<int>(t.size()),
                    SQLITE_STATIC);
}

}  // namespace

void ResultsStore::Put(const StoredRun& run, const Json* parsed) {
  ORTHOLAB_CHECK(st_ != nullptr && st_->put != nullptr,
                 "Put on a read-only store");
  if (!in_transaction_) {
    Exec("BEGIN IMMEDIATE");
    in_transaction_ = true;
  }
  StoreRowBytes row;
  row.index = run.index;
  row.id = run.id;
  row.status = run.status;
  row.message = run.message;
  row.params = run.params;
  row.identity = EncodeField(kIdentity, run.identity);
  row.result = EncodeField(kResult, run.result);
  row.timing = EncodeField(kTiming, run.timing);
  row.folder = run.folder ? 1 : 0;
  Json own;
  if (parsed == nullptr) {
    own = Json::parse(run.result, nullptr, false);
    parsed = &own;
  }
  const auto metrics = FlatMetrics(*parsed);
  if (!metrics.empty()) {
    std::vector<int64_t> ids;  // in rank (key) order: the map's
    for (const auto& [key, value] : metrics) {
      auto it = st_->name_ids.find(key);
      if (it == st_->name_ids.end()) {
        // A name's first value is its usual one: only others are stored.
        const int64_t id = static_cast<int64_t>(st_->names.size());
        sqlite3_stmt* s = st_->put_name;
        sqlite3_bind_int64(s, 1, id);
        BindText(s, 2, key);
        if (value)
          sqlite3_bind_double(s, 3, *value);
        else
          sqlite3_bind_null(s, 3);
        const int rc = sqlite3_step(s);
        sqlite3_reset(s);
        if (rc != SQLITE_DONE) Fail("cannot write variant " + run.id);
        st_->names.push_back({key, value});
        it = st_->name_ids.emplace(key, id).first;
        shared_changed_ = true;
      }
      ids.push_back(it->second);
      if (!SameValue(value, st_->names[static_cast<size_t>(it->second)].usual))
        row.deltas.emplace_back(it->second, value);
    }
    std::sort(row.deltas.begin(), row.deltas.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    auto set = st_->sets.find(ids);
    if (set == st_->sets.end()) {
      const int64_t id = static_cast<int64_t>(st_->set_names.size());
      for (size_t rank = 0; rank < ids.size(); ++rank) {
        sqlite3_stmt* s = st_->put_set;
        sqlite3_bind_int64(s, 1, id);
        sqlite3_bind_int64(s, 2, static_cast<int64_t>(rank));
        sqlite3_bind_int64(s, 3, ids[rank]);
        const int rc = sqlite3_step(s);
        sqlite3_reset(s);
        if (rc != SQLITE_DONE) Fail("cannot write variant " + run.id);
      }
      st_->set_names.push_back(ids);
      set = st_->sets.emplace(ids, id).first;
      shared_changed_ = true;
    }
    row.mset = set->second;
  }
  sqlite3_stmt* s = st_->put;
  sqlite3_bind_int64(s, 1, row.index);
  BindText(s, 2, row.id);
  BindText(s, 3, row.status);
  BindText(s, 4, row.message);
  BindText(s, 5, row.params);
  BindBytes(s, 6, row.identity);
  BindBytes(s, 7, row.result);
  BindBytes(s, 8, row.timing);
  sqlite3_bind_int64(s, 9, row.folder);
  if (row.mset)
    sqlite3_bind_int64(s, 10, *row.mset);
  else
    sqlite3_bind_null(s, 10);
  sqlite3_bind_int64(s, 11, static_cast<int64_t>(RowChecksum(row)));
  const int rc = sqlite3_step(s);
  sqlite3_reset(s);
  if (rc != SQLITE_DONE) Fail("cannot write variant " + run.id);
  sqlite3_bind_int64(st_->clear_deltas, 1, run.index);
  const int rc_clear = sqlite3_step(st_->clear_deltas);
  sqlite3_reset(st_->clear_deltas);
  if (rc_clear != SQLITE_DONE) Fail("cannot write variant " + run.id);
  for (const auto& [name, value] : row.deltas) {
    sqlite3_stmt* p = st_->put_delta;
    sqlite3_bind_int64(p, 1, run.index);
    sqlite3_bind_int64(p, 2, name);
    if (value)
      sqlite3_bind_double(p, 3, *value);
    else
      sqlite3_bind_null(p, 3);
    const int r = sqlite3_step(p);
    sqlite3_reset(p);
    if (r != SQLITE_DONE) Fail("cannot write variant " + run.id);
  }
  if (shared_changed_) {
    PutMeta("shared_fnv1a64", SharedChecksum());
    shared_changed_ = false;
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

// A runs row's columns (kRunColumns) as stored; its deltas are read apart.
StoreRowBytes BytesOf(sqlite3_stmt* s) {
  StoreRowBytes r;
  r.index = sqlite3_column_int64(s, 0);
  r.id = Text(s, 1);
  r.status = Text(s, 2);
  r.message = Text(s, 3);
  r.params = Text(s, 4);
  r.identity = Bytes(s, 5);
  r.result = Bytes(s, 6);
  r.timing = Bytes(s, 7);
  r.folder = sqlite3_column_int64(s, 8);
  if (sqlite3_column_type(s, 9) != SQLITE_NULL)
    r.mset = sqlite3_column_int64(s, 9);
  return r;
}

}  // namespace

StoredRun ResultsStore::RowOf(sqlite3_stmt* s) const {
  StoreRowBytes b = BytesOf(s);
  StoredRun r;
  r.index = b.index;
  r.id = std::move(b.id);
  r.status = std::move(b.status);
  r.message = std::move(b.message);
  r.params = std::move(b.params);
  const char* field = nullptr;
  if (!DecodeInto(kIdentity, b.identity, &r.identity))
    field = "identity";
  else if (!DecodeInto(kResult, b.result, &r.result))
    field = "result";
  else if (!DecodeInto(kTiming, b.timing, &r.timing))
    field = "timing";
  if (field != nullptr)
    throw InputError(path_ + " (variant " + r.id + ")", field,
                     "cannot decompress the stored field (edited or "
                     "damaged?): run the sweep again (--force replaces it)");
  r.folder = b.folder != 0;
  return r;
}

std::optional<StoredRun> ResultsStore::FindOne(
    const std::string& where,
    const std::function<void(sqlite3_stmt*)>& bind) const {
  sqlite3_stmt* s = nullptr;
  const std::string sql = std::string("SELECT ") + kRunColumns +
                          " FROM runs WHERE " + where + " ORDER BY idx LIMIT 1";
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    const std::string m = sqlite3_errmsg(db_);
    sqlite3_finalize(s);
    throw InputError(path_, "", "cannot read the results store: " + m);
  }
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> guard(s,
                                                              sqlite3_finalize);
  bind(s);
  std::optional<StoredRun> r;
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_ROW) r = RowOf(s);
  if (rc != SQLITE_ROW && rc != SQLITE_DONE)
    throw InputError(
        path_, "",
        std::string("cannot read the results store: ") + sqlite3_errmsg(db_));
  return r;
}

std::optional<StoredRun> ResultsStore::FindById(const std::string& id) const {
  return FindOne("id = ?", [&](sqlite3_stmt* s) {
    sqlite3_bind_text(s, 1, id.data(), static_cast<int>(id.size()),
                      SQLITE_STATIC);
  });
}

std::optional<StoredRun> ResultsStore::FindByIndex(int64_t index) const {
  return FindOne("idx = ?",
                 [&](sqlite3_stmt* s) { sqlite3_bind_int64(s, 1, index); });
}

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
  // The names of the sets some row uses.
  std::set<std::string> keys;
  StepRows(db_, path_, "SELECT DISTINCT mset FROM runs WHERE mset IS NOT NULL",
           [&](sqlite3_stmt* s) {
             const int64_t set = sqlite3_column_int64(s, 0);
             if (set < 0 || set >= static_cast<int64_t>(st_->set_names.size()))
               throw InputError(path_, "runs.mset",
                                "names no metric set (edited?)");
             for (int64_t id : st_->set_names[static_cast<size_t>(set)])
               keys.insert(st_->names[static_cast<size_t>(id)].name);
           });
  return {keys.begin(), keys.end()};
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

// Which field of a row whose checksum does not match was edited: the result
// against its own content checksum, the copies of it (identity, status,
// message, metrics) against the verified result.
std::string ResultsStore::EditedField(const StoreRowBytes& row) const {
  std::string identity, result, timing;
  if (!DecodeInto(kResult, row.result, &result)) return "result";
  Json parsed;
  std::string why;
  if (!VerifyResultText(result,
                        (fs::path(path_).parent_path() / row.id).string(),
                        &parsed, &why))
    return "result (" + why + ")";
  if (!DecodeInto(kIdentity, row.identity, &identity) ||
      identity != parsed.value("identity", Json()).dump())
    return "identity";
  if (row.status != parsed.value("status", "error")) return "status";
  if (row.message != parsed.value("message", "")) return "message";
  const auto metrics = FlatMetrics(parsed);
  std::map<std::string, std::optional<double>> stored;
  if (row.mset) {
    if (*row.mset < 0 ||
        *row.mset >= static_cast<int64_t>(st_->set_names.size()))
      return "mset";
    for (int64_t id : st_->set_names[static_cast<size_t>(*row.mset)])
      stored[st_->names[static_cast<size_t>(id)].name] =
          st_->names[static_cast<size_t>(id)].usual;
  }
  for (const auto& [id, value] : row.deltas) {
    if (id < 0 || id >= static_cast<int64_t>(st_->names.size()))
      return "metric_deltas";
    stored[st_->names[static_cast<size_t>(id)].name] = value;
  }
  for (const auto& [key, value] : metrics) {
    auto it = stored.find(key);
    if (it == stored.end() || !SameValue(it->second, value))
      return "metric " + key;
  }
  if (stored.size() != metrics.size()) return "metric_deltas";
  if (!DecodeInto(kTiming, row.timing, &timing)) return "timing";
  return "timing, params, id or folder";
}

int64_t ResultsStore::VerifyRows() const {
  const std::map<std::string, std::string> meta = Meta();
  auto shared = meta.find("shared_fnv1a64");
  const bool empty =
      st_->names.empty() && !st_->dicts[0] && !st_->dicts[1] && !st_->dicts[2];
  if (shared == meta.end() ? !empty : shared->second != SharedChecksum())
    throw InputError(path_, "meta.shared_fnv1a64",
                     "the dictionaries or metric names do not match their "
                     "checksum (edited?): run the sweep again (--force "
                     "replaces it)");
  sqlite3_stmt* deltas = nullptr;
  if (sqlite3_prepare_v2(db_,
                         "SELECT idx, name_id, value FROM metric_deltas ORDER "
                         "BY idx, name_id",
                         -1, &deltas, nullptr) != SQLITE_OK) {
    sqlite3_finalize(deltas);
    throw InputError(
        path_, "",
        std::string("cannot read the results store: ") + sqlite3_errmsg(db_));
  }
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> guard(deltas,
                                                              sqlite3_finalize);
  int delta_rc = sqlite3_step(deltas);
  int64_t rows = 0;
  StepRows(db_, path_,
           std::string("SELECT ") + kRunColumns + " FROM runs ORDER BY idx",
           [&](sqlite3_stmt* s) {
             StoreRowBytes r = BytesOf(s);
             // Deltas of indices without a row are edits too.
             while (delta_rc == SQLITE_ROW &&
                    sqlite3_column_int64(deltas, 0) <= r.index) {
               const int64_t at = sqlite3_column_int64(deltas, 0);
               if (at < r.index)
                 throw InputError(path_, "metric_deltas",
                                  "a metric of index " + std::to_string(at) +
                                      ", which has no row (edited?)");
               r.deltas.emplace_back(sqlite3_column_int64(deltas, 1),
                                     Real(deltas, 2));
               delta_rc = sqlite3_step(deltas);
             }
             if (static_cast<uint64_t>(sqlite3_column_int64(s, 10)) !=
                 RowChecksum(r))
               throw InputError(
                   path_ + " (variant " + r.id + ")", EditedField(r),
                   "the row does not match its checksum (edited?): "
                   "run the sweep again (--force replaces it)");
             ++rows;
           });
  if (delta_rc == SQLITE_ROW)
    throw InputError(path_, "metric_deltas",
                     "a metric of index " +
                         std::to_string(sqlite3_column_int64(deltas, 0)) +
                         ", which has no row (edited?)");
  return rows;
}

}  // namespace ortholab
