#include "report/store_query.h"

#include <sqlite3.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string_view>
#include <system_error>

#include "core/error.h"
#include "core/input.h"
#include "core/json_reader.h"
#include "core/text.h"
#include "report/results_store.h"
#include "report/table.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

struct CloseDb {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
struct FinalizeStmt {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, CloseDb>;
using Stmt = std::unique_ptr<sqlite3_stmt, FinalizeStmt>;

// `name` as an SQL identifier: "..." with inner quotes doubled.
std::string Identifier(const std::string& name) {
  std::string q = "\"";
  for (char c : name) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// `s` as an SQL string literal.
std::string Literal(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

// A store's path as a read-only SQLite URI (RFC 3986 escapes for what a
// URI path cannot hold as it is).
std::string ReadOnlyUri(const std::string& file) {
  std::string uri = "file:";
  for (unsigned char c : fs::absolute(file).lexically_normal().string()) {
    if (c == '%' || c == '?' || c == '#' || c < 0x21 || c > 0x7e) {
      static const char* hex = "0123456789ABCDEF";
      uri += '%';
      uri += hex[c >> 4];
      uri += hex[c & 15];
    } else {
      uri += static_cast<char>(c);
    }
  }
  return uri + "?mode=ro";
}

void Exec(sqlite3* db, const std::string& sql) {
  char* error = nullptr;
  if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string why = error ? error : sqlite3_errmsg(db);
    sqlite3_free(error);
    throw std::runtime_error("query: " + why + " (in: " + sql + ")");
  }
}

// The rows of a one-column query over the connection (the stores' meta).
std::vector<std::string> Strings(sqlite3* db, const std::string& sql,
                                 const std::string& file) {
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &raw, nullptr) != SQLITE_OK)
    throw InputError(file, "",
                     std::string("not a results store: ") + sqlite3_errmsg(db));
  Stmt stmt(raw);
  std::vector<std::string> out;
  int rc;
  while ((rc = sqlite3_step(raw)) == SQLITE_ROW) {
    const unsigned char* text = sqlite3_column_text(raw, 0);
    out.emplace_back(text ? reinterpret_cast<const char*>(text) : "");
  }
  if (rc != SQLITE_DONE)
    throw InputError(
        file, "", std::string("cannot read the store: ") + sqlite3_errmsg(db));
  return out;
}

// What the views need of one attached store: its plan and swept paths.
struct StoreInfo {
  std::string file, schema, plan, paths;
};

StoreInfo ReadStoreInfo(sqlite3* db, const std::string& alias,
                        const std::string& file) {
  StoreInfo info{file, "", "", ""};
  const std::string base = "SELECT value FROM " + alias + ".meta WHERE key = ";
  auto one = [&](const char* key) {
    std::vector<std::string> v = Strings(db, base + Literal(key), file);
    return v.empty() ? std::string() : v.front();
  };
  info.schema = one("store_schema");
  if (info.schema != std::to_string(kStoreSchema))
    throw InputError(file, "meta.store_schema",
                     "expected store schema " + std::to_string(kStoreSchema) +
                         ", got " + QuoteForMessage(info.schema, '"') +
                         " (written by another version of ortholab?)");
  info.plan = one("plan_identity");
  info.paths = one("paths");
  // The tables the views read, with the columns they use.
  Strings(
      db,
      "SELECT idx, id, status, message, params FROM " + alias + ".runs LIMIT 0",
      file);
  Strings(db,
          "SELECT idx, name_id, value FROM " + alias + ".metric_deltas LIMIT 0",
          file);
  return info;
}

// The swept paths a store's meta names (a JSON array of strings).
std::vector<std::string> SweptPaths(const StoreInfo& info) {
  Json paths = Json::parse(info.paths, nullptr, false);
  std::vector<std::string> out;
  if (paths.is_array()) {
    for (const auto& p : paths) {
      if (!p.is_string()) {
        out.clear();
        break;
      }
      out.push_back(p.get<std::string>());
    }
  }
  if (out.size() != (paths.is_array() ? paths.size() : size_t{1}))
    throw InputError(info.file, "meta.paths",
                     "expected a JSON array of swept paths, got " +
                         QuoteForMessage(info.paths, '"'));
  return out;
}

// `select` (with ALIAS for the store) over every store, UNION ALL.
std::string Union(size_t stores, const std::string& select) {
  std::string sql;
  for (size_t i = 0; i < stores; ++i) {
    std::string one = select;
    for (size_t at; (at = one.find("ALIAS")) != std::string::npos;)
      one.replace(at, 5, "s" + std::to_string(i));
    for (size_t at; (at = one.find("(K,")) != std::string::npos;)
      one.replace(at, 3, "(" + std::to_string(i) + ",");
    sql += (i ? " UNION ALL " : "") + one;
  }
  return sql;
}

// ortholab_text(K, FIELD, BYTES): the text a compressed field of store sK
// holds (docs/sweep.md, "Querying a sweep"); deterministic.
void DecodeFunction(sqlite3_context* context, int, sqlite3_value** argv) {
  const auto* stores =
      static_cast<const std::vector<ResultsStore>*>(sqlite3_user_data(context));
  const int64_t k = sqlite3_value_int64(argv[0]);
  const unsigned char* field = sqlite3_value_text(argv[1]);
  if (k < 0 || k >= static_cast<int64_t>(stores->size()) || field == nullptr) {
    sqlite3_result_error(context, "ortholab_text: no such store or field", -1);
    return;
  }
  std::optional<std::string> bytes;
  if (sqlite3_value_type(argv[2]) != SQLITE_NULL) {
    const void* b = sqlite3_value_blob(argv[2]);
    const int n = sqlite3_value_bytes(argv[2]);
    bytes = b ? std::string(static_cast<const char*>(b), static_cast<size_t>(n))
              : std::string();
  }
  try {
    const std::string text = (*stores)[static_cast<size_t>(k)].DecodeField(
        reinterpret_cast<const char*>(field), bytes);
    sqlite3_result_text(context, text.data(), static_cast<int>(text.size()),
                        SQLITE_TRANSIENT);
  } catch (const std::exception& e) {
    sqlite3_result_error(context, e.what(), -1);
  }
}

void CreateViews(sqlite3* db, size_t stores,
                 const std::vector<std::string>& paths) {
  // The stores' tables as schema 1 had them: the compressed fields as
  // text, the metrics by key.
  Exec(db, "CREATE TEMP VIEW runs AS " +
               Union(stores,
                     "SELECT idx, id, status, message, params, "
                     "ortholab_text(K, 'identity', identity) AS identity, "
                     "ortholab_text(K, 'result', result) AS result, "
                     "ortholab_text(K, 'timing', timing) AS timing, folder "
                     "FROM ALIAS.runs"));
  // One view of each store's metrics (idx, id, key, value) in (idx, key)
  // order: a row's set's names, with its value where it differs from the
  // name's usual one.
  for (size_t i = 0; i < stores; ++i) {
    const std::string a = "s" + std::to_string(i);
    Exec(db, "CREATE TEMP VIEW " + a + "_metrics AS SELECT r.idx AS idx, " +
                 "r.id AS id, n.name AS key, CASE WHEN d.idx IS NULL THEN " +
                 "n.usual ELSE d.value END AS value FROM " + a +
                 ".runs AS r JOIN " + a +
                 ".metric_sets AS s ON s.set_id = " + "r.mset JOIN " + a +
                 ".metric_names AS n ON n.name_id = " + "s.name_id LEFT JOIN " +
                 a + ".metric_deltas AS d ON " +
                 "d.idx = r.idx AND d.name_id = s.name_id ORDER BY r.idx, " +
                 "s.rank");
  }
  Exec(db, "CREATE TEMP VIEW metric_values AS " +
               Union(stores, "SELECT idx, key, value FROM ALIAS_metrics"));
  std::string columns;
  for (size_t k = 0; k < paths.size(); ++k)
    columns += ", json_extract(params, '$[" + std::to_string(k) + "]') AS " +
               Identifier(paths[k]);
  Exec(db, "CREATE TEMP VIEW variants AS " +
               Union(stores, "SELECT idx, id, status, message" + columns +
                                 " FROM ALIAS.runs"));
  // "windows.W.KEY": W up to the next dot, KEY the rest.
  const std::string rest = "substr(m.key, 9)";
  const std::string dot = "instr(" + rest + ", '.')";
  const std::string is_window = "substr(m.key, 1, 8) = 'windows.' AND " + dot +
                                " > 1 AND " + dot + " < length(" + rest + ")";
  const std::string from = " FROM ALIAS_metrics AS m";
  Exec(db, "CREATE TEMP VIEW metrics AS " +
               Union(stores,
                     "SELECT m.idx AS idx, m.id AS id, m.key AS key, "
                     "m.value AS value" +
                         from + " WHERE NOT (" + is_window + ")"));
  Exec(db,
       "CREATE TEMP VIEW windows AS " +
           Union(stores, "SELECT m.idx AS idx, m.id AS id, substr(" + rest +
                             ", 1, " + dot + " - 1) AS window, substr(" + rest +
                             ", " + dot + " + 1) AS key, m.value AS value" +
                             from + " WHERE " + is_window));
}

// The query refuses ATTACH and DETACH (PRAGMA query_only refuses writes).
int Authorize(void*, int action, const char*, const char*, const char*,
              const char*) {
  return action == SQLITE_ATTACH || action == SQLITE_DETACH ? SQLITE_DENY
                                                            : SQLITE_OK;
}

// InputError("SQL", "", ...) naming byte `offset` of the query.
[[noreturn]] void QueryError(const std::string& sql, int offset,
                             const std::string& what) {
  std::string where;
  if (offset >= 0 && static_cast<size_t>(offset) <= sql.size()) {
    size_t line = 0, column = 0;
    LineColumn(sql, static_cast<size_t>(offset), &line, &column);
    where = "at character " + std::to_string(offset + 1) + " (line " +
            std::to_string(line) + ", column " + std::to_string(column) +
            (static_cast<size_t>(offset) < sql.size()
                 ? ", at " + QuoteForMessage(
                                 std::string_view(sql).substr(offset, 20), '\'')
                 : std::string(", at the end")) +
            "): ";
  }
  throw InputError("SQL", "", where + what);
}

// Only whitespace and comments (and semicolons) from `at` on.
bool OnlyBlank(const char* at) {
  while (*at) {
    if (*at == ';' || *at == ' ' || *at == '\t' || *at == '\n' || *at == '\r') {
      ++at;
    } else if (at[0] == '-' && at[1] == '-') {
      while (*at && *at != '\n') ++at;
    } else if (at[0] == '/' && at[1] == '*') {
      const char* end = std::strstr(at + 2, "*/");
      if (!end) return false;
      at = end + 2;
    } else {
      return false;
    }
  }
  return true;
}

// One cell as text (Markdown, CSV) and as JSON.
std::string CellText(sqlite3_stmt* s, int c) {
  switch (sqlite3_column_type(s, c)) {
    case SQLITE_NULL:
      return "";
    case SQLITE_INTEGER:
      return std::to_string(sqlite3_column_int64(s, c));
    case SQLITE_FLOAT:
      return FormatNumber(sqlite3_column_double(s, c), kShortestDigits);
    case SQLITE_BLOB: {
      const auto* b =
          static_cast<const unsigned char*>(sqlite3_column_blob(s, c));
      std::string hex = "x'";
      static const char* digits = "0123456789abcdef";
      for (int i = 0, n = sqlite3_column_bytes(s, c); i < n; ++i) {
        hex += digits[b[i] >> 4];
        hex += digits[b[i] & 15];
      }
      return hex + "'";
    }
    default: {
      const unsigned char* t = sqlite3_column_text(s, c);
      return std::string(reinterpret_cast<const char*>(t),
                         static_cast<size_t>(sqlite3_column_bytes(s, c)));
    }
  }
}

std::string CellJson(sqlite3_stmt* s, int c) {
  switch (sqlite3_column_type(s, c)) {
    case SQLITE_NULL:
      return "null";
    case SQLITE_INTEGER:
      return std::to_string(sqlite3_column_int64(s, c));
    case SQLITE_FLOAT:
      return Json(sqlite3_column_double(s, c)).dump();  // inf: null
    default:
      return Json(CellText(s, c))
          .dump(-1, ' ', false, Json::error_handler_t::replace);
  }
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// Steps `stmt` to its end, writing each row in `format`.
void WriteRows(sqlite3* db, sqlite3_stmt* stmt, const std::string& sql,
               QueryFormat format, std::ostream& out) {
  const int n = sqlite3_column_count(stmt);
  std::vector<std::string> header;
  for (int c = 0; c < n; ++c) {
    const char* name = sqlite3_column_name(stmt, c);
    header.emplace_back(name ? name : "");
  }
  std::vector<std::vector<std::string>> rows;  // Markdown pads: all at once
  if (format == QueryFormat::kCsv) {
    for (int c = 0; c < n; ++c) out << (c ? "," : "") << CsvField(header[c]);
    out << "\n";
  }
  if (format == QueryFormat::kJson) out << "[";
  int64_t count = 0;
  int rc;
  while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) {
    if (format == QueryFormat::kMarkdown) {
      std::vector<std::string> row;
      for (int c = 0; c < n; ++c) row.push_back(CellText(stmt, c));
      rows.push_back(std::move(row));
    } else if (format == QueryFormat::kCsv) {
      for (int c = 0; c < n; ++c)
        out << (c ? "," : "") << CsvField(CellText(stmt, c));
      out << "\n";
    } else {
      out << (count ? ",\n" : "\n") << "{";
      for (int c = 0; c < n; ++c)
        out << (c ? ", " : "") << Json(header[c]).dump() << ": "
            << CellJson(stmt, c);
      out << "}";
    }
    ++count;
  }
  if (rc != SQLITE_DONE) QueryError(sql, -1, sqlite3_errmsg(db));
  if (format == QueryFormat::kJson) out << (count ? "\n]\n" : "]\n");
  if (format == QueryFormat::kMarkdown && n > 0)
    out << MarkdownTable(header, rows);
}

}  // namespace

QueryFormat ParseQueryFormat(const std::string& name) {
  if (name == "md" || name == "markdown") return QueryFormat::kMarkdown;
  if (name == "csv") return QueryFormat::kCsv;
  if (name == "json") return QueryFormat::kJson;
  throw InputError("--format", "",
                   "expected md, csv or json, got " + QuoteForMessage(name));
}

void QueryStores(const std::vector<std::string>& dirs, const std::string& sql,
                 QueryFormat format, std::ostream& out) {
  if (dirs.empty())
    throw InputError("query", "", "expected at least one sweep folder");
  sqlite3* raw = nullptr;
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_MEMORY |
                    SQLITE_OPEN_URI | SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(":memory:", &raw, flags, nullptr) != SQLITE_OK) {
    sqlite3_close_v2(raw);
    throw std::runtime_error("query: cannot open an SQLite connection");
  }
  Db db(raw);
  const int most = sqlite3_limit(raw, SQLITE_LIMIT_ATTACHED, -1);
  if (dirs.size() > static_cast<size_t>(most))
    throw InputError(dirs[most], "",
                     "a query reads at most " + std::to_string(most) +
                         " stores (SQLite's limit); merge the shards first");
  std::vector<StoreInfo> stores;
  std::vector<ResultsStore> opened;  // the same stores, to verify and decode
  std::set<std::string> seen;
  for (size_t i = 0; i < dirs.size(); ++i) {
    const std::string file = (fs::path(dirs[i]) / kStoreFileName).string();
    std::error_code ec;
    if (!ResultsStore::Exists(dirs[i]))
      throw InputError(dirs[i], "",
                       "no results store (" + std::string(kStoreFileName) +
                           "): not a sweep folder, or a sweep written with "
                           "--layout folders by an older ortholab");
    const std::string canonical = fs::weakly_canonical(file, ec).string();
    if (!seen.insert(canonical).second)
      throw InputError(dirs[i], "", "given twice (its rows would count twice)");
    const std::string alias = "s" + std::to_string(i);
    sqlite3_stmt* attach = nullptr;
    sqlite3_prepare_v2(raw, ("ATTACH ?1 AS " + alias).c_str(), -1, &attach,
                       nullptr);
    Stmt guard(attach);
    const std::string uri = ReadOnlyUri(file);
    sqlite3_bind_text(attach, 1, uri.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(attach) != SQLITE_DONE)
      throw InputError(
          file, "",
          std::string("cannot open the store: ") + sqlite3_errmsg(raw));
    stores.push_back(ReadStoreInfo(raw, alias, file));
    if (stores.back().plan != stores.front().plan)
      throw InputError(file, "meta.plan_identity",
                       "another sweep than " + stores.front().file +
                           " (the shards of one query share one plan)");
    // Every row verified before any is answered (a tampered one names its
    // variant and field).
    opened.push_back(ResultsStore::OpenReadOnly(dirs[i]));
    opened.back().VerifyRows();
  }
  if (sqlite3_create_function_v2(
          raw, "ortholab_text", 3, SQLITE_UTF8 | SQLITE_DETERMINISTIC, &opened,
          DecodeFunction, nullptr, nullptr, nullptr) != SQLITE_OK)
    throw std::runtime_error("query: cannot register ortholab_text");
  CreateViews(raw, stores.size(), SweptPaths(stores.front()));
  Exec(raw, "PRAGMA query_only = ON");
  sqlite3_set_authorizer(raw, Authorize, nullptr);

  sqlite3_stmt* user = nullptr;
  const char* tail = nullptr;
  if (sqlite3_prepare_v2(raw, sql.c_str(), static_cast<int>(sql.size()), &user,
                         &tail) != SQLITE_OK) {
    int at = sqlite3_error_offset(raw);
    // An unfinished statement fails at its end.
    if (at < 0 && !sqlite3_complete(sql.c_str()))
      at = static_cast<int>(sql.size());
    QueryError(sql, at, sqlite3_errmsg(raw));
  }
  Stmt stmt(user);
  if (user == nullptr) QueryError(sql, -1, "expected an SQL statement");
  if (tail && !OnlyBlank(tail))
    QueryError(sql, static_cast<int>(tail - sql.c_str()),
               "expected one SQL statement (a query reads: run them one by "
               "one)");
  if (!sqlite3_stmt_readonly(user))
    QueryError(sql, 0, "not a read-only statement (a query never writes)");
  WriteRows(raw, user, sql, format, out);
}

}  // namespace ortholab
