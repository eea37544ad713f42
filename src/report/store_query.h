// `ortholab query`: read-only SQL over the results stores (results.sqlite,
// report/results_store.h) of one sweep folder or of several shard folders of
// one sweep, with the documented views (docs/sweep.md, "Querying a sweep").
#pragma once

#include <ostream>
#include <string>
#include <vector>

namespace ortholab {

enum class QueryFormat { kMarkdown, kCsv, kJson };

// "md" (or "markdown"), "csv", "json". Throws InputError("--format", "", ...)
// for anything else.
QueryFormat ParseQueryFormat(const std::string& name);

// Runs one SQL statement over the stores of `dirs` (each a folder holding
// results.sqlite) and writes its rows to `out`: Markdown (a padded table),
// CSV (RFC 4180, a header line) or JSON (an array of objects, keys in column
// order). The stores are opened read-only and the connection refuses any
// write, ATTACH or DETACH. Each store is attached as s0, s1, ... (in the
// order given) and these TEMP views (never written to a file) union them:
//   runs  the stores' runs, identity, result and timing decompressed by the
//     connection's ortholab_text(K, FIELD, BYTES);
//   metric_values(idx, key, value)  every flattened metric, rebuilt from
//     the stores' metric sets, names and deltas in (idx, key) order;
//   variants(idx, id, status, message, <one column per swept path, named by
//     the path>);
//   metrics(idx, id, key, value)  the flattened metrics outside "windows.";
//   windows(idx, id, window, key, value)  "windows.W.KEY" as W and KEY.
// Before the query runs, every row of every store is verified against its
// checksum (ResultsStore::VerifyRows): a tampered row is InputError naming
// the store, the variant and the field.
// Throws InputError naming the folder for a missing store, a file that is
// not a store (or of another store_schema), stores of different plans, the
// same store twice or more stores than SQLite attaches; and
// InputError("SQL", "", ...) naming the position (character, line and
// column) for a query SQLite rejects, that is not one statement, or that
// writes.
void QueryStores(const std::vector<std::string>& dirs, const std::string& sql,
                 QueryFormat format, std::ostream& out);

}  // namespace ortholab
