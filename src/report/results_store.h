// A sweep's (or shard's) results store: DIR/results.sqlite, an SQLite
// database in WAL mode with one writer, the sweep's parent, which Put()s
// each variant's outcome and Commit()s in transactions; a kill -9 at any
// moment loses at most the rows of the open transaction (they run again on
// resume). Readers open it read-only beside the writer. The schema
// (docs/sweep.md "The results store"), version kStoreSchema:
//   meta(key, value)      store_schema, result_schema, plan_identity,
//                         plan_size, paths, shard, ortholab_version,
//                         shared_fnv1a64
//   dicts(field, data)    each compressed field's dictionary: its first value
//   runs(idx, id, status, message, params, identity, result, timing, folder,
//        mset, sum)       identity, result, timing raw deflate against their
//                         dictionary (NULL: "", an empty blob: the
//                         dictionary itself); sum the row's checksum
//   metric_names(name_id, name, usual)  every metric key once, with its
//                         first value
//   metric_sets(set_id, rank, name_id)  the keys a row has (runs.mset)
//   metric_deltas(idx, name_id, value)  a row's values other than usual
// Metrics are every scalar under result "metrics" by dotted key
// ("windows.approach.overshoot_pct"): numbers, booleans 0/1, null and strings
// NULL. `result` (decompressed: result.json's exact bytes) is authoritative:
// a reader verifies its content checksum (report/result.h VerifyResultText)
// before believing it. Only this file's .cc includes SQLite's and zlib's
// headers (and the query's SQLite's).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"

struct sqlite3;
struct sqlite3_stmt;

namespace ortholab {

inline constexpr int kStoreSchema = 2;
inline constexpr const char* kStoreFileName = "results.sqlite";

struct StoredRun {
  int64_t index = 0;
  std::string id, status, message;
  std::string params;    // JSON array text of the swept values, paths() order
  std::string identity;  // JSON text of result.json "identity"
  std::string result;    // result.json bytes
  std::string timing;    // timing.json bytes ("" none)
  bool folder = false;   // DIR/<id>/ holds files of this run
};

// Raw deflate (RFC 1951, level 9) of `text` against the preset dictionary
// `dict`: how the store compresses a field (docs/sweep.md, "Compressed
// rows"); for tools and tests that write a row by hand.
std::string StoreDeflate(const std::string& dict, const std::string& text);

struct StoreRowBytes;  // a row's columns as stored (the .cc's)
class StoreCodec;

class ResultsStore {
 public:
  // Opens DIR/results.sqlite for writing, creating it (schema, meta) if
  // absent. `meta` is an object of the meta keys (strings, or JSON stored as
  // its dump); store_schema and result_schema are added here. One writer per
  // store: an flock on the file; a second writer gets InputError("--out",
  // "", "... is being written by another sweep"). An existing store of
  // another plan_identity or store_schema: InputError unless `replace`,
  // which empties it first.
  static ResultsStore OpenForWriting(const std::string& dir, const Json& meta,
                                     bool replace = false);
  // Read-only; InputError(file, "", ...) when absent, not a store, or of
  // another store_schema.
  static ResultsStore OpenReadOnly(const std::string& dir);
  static bool Exists(const std::string& dir);

  ResultsStore(ResultsStore&&) noexcept;
  ResultsStore& operator=(ResultsStore&&) noexcept;
  ResultsStore(const ResultsStore&) = delete;
  ResultsStore& operator=(const ResultsStore&) = delete;
  ~ResultsStore();  // commits nothing: an open transaction is rolled back

  // Replaces the row of the same idx (and its metric deltas) inside the
  // open transaction (begun when none is). `parsed` (optional) is
  // run.result parsed already, to flatten its metrics without parsing again.
  void Put(const StoredRun& run, const Json* parsed = nullptr);
  void Commit();  // ends the open transaction (none open: nothing)
  // Rows Put since the last Commit.
  int64_t pending() const { return pending_; }
  std::optional<StoredRun> FindById(const std::string& id) const;
  std::optional<StoredRun> FindByIndex(int64_t index) const;
  // Every row in index order, streamed (not all in memory).
  void ForEach(const std::function<void(const StoredRun&)>& each) const;
  // Every row's idx in index order (reads nothing else).
  void ForEachIndex(const std::function<void(int64_t)>& each) const;
  int64_t Count() const;
  // The distinct metric keys of the rows, sorted (byte order): the summary's
  // metric columns.
  std::vector<std::string> MetricKeys() const;
  std::map<std::string, std::string> Meta() const;
  // Verifies every row against its checksum (runs.sum) and the
  // dictionaries and metric names against meta shared_fnv1a64; returns the
  // rows' count. An edited row: InputError("DIR/results.sqlite (variant
  // ID)", FIELD, ...), FIELD the edited one as far as the row's copies of
  // its verified result tell.
  int64_t VerifyRows() const;
  // The text a compressed field ("identity", "result", "timing") holds:
  // `bytes` as runs has them (nullopt: NULL). InputError when they do not
  // decompress.
  std::string DecodeField(const std::string& field,
                          const std::optional<std::string>& bytes) const;
  std::string path() const { return path_; }
  // The descriptor whose flock makes this the one writer (-1 when read
  // only). A forked worker must close its copy: a copy keeps the lock after
  // the writer dies, so a resume would wait for the writer's orphans.
  int writer_lock_fd() const { return lock_fd_; }
  sqlite3* handle() const { return db_; }  // for read-only SQL (query)

 private:
  ResultsStore() = default;
  void Close();
  void Exec(const char* sql) const;
  void LoadShared();
  std::string SharedChecksum() const;
  void PutMeta(const std::string& key, const std::string& value);
  std::optional<std::string> EncodeField(int field, const std::string& text);
  bool DecodeInto(int field, const std::optional<std::string>& bytes,
                  std::string* text) const;
  StoredRun RowOf(sqlite3_stmt* s) const;
  std::optional<StoredRun> FindOne(
      const std::string& where,
      const std::function<void(sqlite3_stmt*)>& bind) const;
  std::string EditedField(const StoreRowBytes& row) const;
  [[noreturn]] void Fail(const std::string& what) const;
  std::string path_;
  sqlite3* db_ = nullptr;
  int lock_fd_ = -1;  // the writer's flock
  bool in_transaction_ = false;
  int64_t pending_ = 0;
  bool shared_changed_ = false;  // dictionaries, names or sets to checksum
  struct Statements;
  std::unique_ptr<Statements> st_;
};

}  // namespace ortholab
