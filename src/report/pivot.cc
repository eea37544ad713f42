#include "report/pivot.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <utility>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "core/json_reader.h"
#include "core/text.h"
#include "report/results_dir.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr char kStatusAxis[] = "status";

std::string AggregateName(Aggregate a) {
  return EnumName(a, {"mean", "min", "max", "mean ± 95 % interval"});
}

// The 0.975 quantile of Student's t with `df` degrees of freedom: exact to
// four digits from a table up to 30, then the Cornish-Fisher expansion
// about the normal quantile (error below 1e-4 there).
double StudentT975(int64_t df) {
  static const double kTable[] = {
      12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
      2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
      2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  if (df >= 1 && df <= 30) return kTable[df - 1];
  const double z = 1.959964, n = static_cast<double>(df);
  return z + (z * z * z + z) / (4.0 * n) +
         (5.0 * std::pow(z, 5) + 16.0 * z * z * z + 3.0 * z) / (96.0 * n * n);
}

std::string JoinList(const std::vector<std::string>& items) {
  if (items.empty()) return "none";
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + items[i];
  return out;
}

struct Accum {
  double sum = 0.0;
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  int64_t n = 0;

  // Welford's running mean and sum of squared deviations (for kCi95).
  double mean = 0.0, m2 = 0.0;

  void Add(double v) {
    sum += v;
    min = std::min(min, v);
    max = std::max(max, v);
    ++n;
    const double delta = v - mean;
    mean += delta / static_cast<double>(n);
    m2 += delta * (v - mean);
  }
  // Half-width of the 95 % interval of the mean; unset below 2 values.
  std::optional<double> HalfWidth95() const {
    if (n < 2) return std::nullopt;
    const double sd = std::sqrt(m2 / static_cast<double>(n - 1));
    return StudentT975(n - 1) * sd / std::sqrt(static_cast<double>(n));
  }
  std::optional<double> Value(Aggregate a) const {
    if (n == 0) return std::nullopt;
    switch (a) {
      case Aggregate::kMean:
      case Aggregate::kCi95:
        return sum / static_cast<double>(n);
      case Aggregate::kMin:
        return min;
      case Aggregate::kMax:
        return max;
    }
    return std::nullopt;
  }
};

// The distinct values of one axis, in first-appearance order.
class Axis {
 public:
  size_t Index(const Json& v) {
    auto it = index_.find(v);
    if (it != index_.end()) return it->second;
    index_.emplace(v, values_.size());
    values_.push_back(v);
    return values_.size() - 1;
  }
  size_t size() const { return values_.size(); }

  // Labels as the table prints them; compact JSON for all when two distinct
  // values would otherwise look the same (0.12341 and 0.12342 at %.4g).
  std::vector<std::string> Labels() const {
    std::vector<std::string> out;
    for (const auto& v : values_) out.push_back(Label(v));
    std::vector<std::string> sorted = out;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
      for (size_t i = 0; i < values_.size(); ++i) out[i] = values_[i].dump();
    }
    return out;
  }

 private:
  static std::string Label(const Json& v) {
    if (v.is_number_integer()) return v.dump();
    if (v.is_number()) return FormatNumber(v.get<double>(), kTableDigits);
    if (v.is_string()) return v.get<std::string>();
    return v.dump();
  }

  std::vector<Json> values_;
  std::map<Json, size_t> index_;
};

// Accumulates the cells while the summary streams past.
class Pivot {
 public:
  Pivot(std::string file, const PivotOptions& o)
      : file_(std::move(file)),
        o_(o),
        metrics_(o.metrics.empty() ? std::vector<std::string>{"ah"}
                                   : o.metrics) {
    // A 1-D pivot is a 2-D one with a single column.
    if (o_.cols.empty()) cols_.Index(Json());
  }

  void OnHead(const Json& head) {
    if (have_head_) throw InputError(file_, "head", "appears twice");
    if (!head.is_object()) {
      throw InputError(file_, "head",
                       "expected an object, got " + DescribeJson(head));
    }
    const std::vector<std::string> paths = StringList(head, "paths");
    const std::vector<std::string> keys = StringList(head, "metrics");
    auto check_axis = [&](const std::string& option, const std::string& p) {
      if (p == kStatusAxis ||
          std::find(paths.begin(), paths.end(), p) != paths.end()) {
        return;
      }
      throw InputError(option, "",
                       "\"" + p + "\" is not a swept path of " + file_ +
                           " nor \"status\" (swept paths: " + JoinList(paths) +
                           ")");
    };
    check_axis("--rows", o_.rows);
    if (!o_.cols.empty()) check_axis("--cols", o_.cols);
    for (const auto& m : metrics_) {
      if (std::find(keys.begin(), keys.end(), m) == keys.end()) {
        throw InputError("--metric", "",
                         "\"" + m + "\" is not a metric of " + file_ +
                             " (metrics: " + JoinList(keys) + ")");
      }
    }
    have_head_ = true;
    // Variants that came before the head (hand-written files) waited.
    for (auto& [index, v] : pending_) OnVariant(v, index);
    pending_.clear();
  }

  void OnVariant(Json& v, int64_t index) {
    if (!have_head_) {
      pending_.emplace_back(index, std::move(v));
      return;
    }
    const std::string base = "variants." + std::to_string(index);
    if (!v.is_object()) {
      throw InputError(file_, base,
                       "expected an object, got " + DescribeJson(v));
    }
    const Json& status = Member(v, base, "status");
    if (!status.is_string()) {
      throw InputError(file_, base + ".status",
                       "expected a string, got " + DescribeJson(status));
    }
    const Json& params = Member(v, base, "params");
    if (!params.is_object()) {
      throw InputError(file_, base + ".params",
                       "expected an object, got " + DescribeJson(params));
    }
    const Json& metrics = Member(v, base, "metrics");
    if (!metrics.is_object()) {
      throw InputError(file_, base + ".metrics",
                       "expected an object, got " + DescribeJson(metrics));
    }
    auto axis_value = [&](const std::string& p) -> const Json& {
      if (p == kStatusAxis) return status;
      auto it = params.find(p);
      if (it == params.end()) {
        throw InputError(file_, base + ".params",
                         "no value for the swept path \"" + p + "\"");
      }
      return *it;
    };
    const size_t r = rows_.Index(axis_value(o_.rows));
    const size_t c = o_.cols.empty() ? 0 : cols_.Index(axis_value(o_.cols));
    if (o_.ok_only && status.get<std::string>() != "ok") return;

    std::vector<Accum>& cell = cells_[{r, c}];
    cell.resize(metrics_.size());
    for (size_t k = 0; k < metrics_.size(); ++k) {
      auto it = metrics.find(metrics_[k]);
      if (it == metrics.end() || it->is_null()) continue;
      if (!it->is_number()) {
        throw InputError("--metric", "",
                         "\"" + metrics_[k] +
                             "\" cannot be aggregated: it is not a number in " +
                             file_ + " at " + base + ".metrics (" +
                             DescribeJson(*it) + ")");
      }
      cell[k].Add(it->get<double>());
    }
  }

  void Finish() const {
    if (!have_head_) throw InputError(file_, "head", "missing");
  }

  std::string Render(TableFormat format) const {
    const std::string prefix = format == TableFormat::kMarkdown ? "## "
                               : format == TableFormat::kCsv    ? "# "
                                                                : "% ";
    const std::string note = format == TableFormat::kMarkdown ? "" : prefix;
    const std::string empty = format == TableFormat::kCsv ? "" : "-";
    const bool two_d = !o_.cols.empty();
    const std::vector<std::string> row_labels = rows_.Labels();
    const std::vector<std::string> col_labels =
        two_d ? cols_.Labels() : std::vector<std::string>{};

    std::string out;
    for (size_t k = 0; k < metrics_.size(); ++k) {
      // values[r][c] and the count range over non-empty cells.
      std::vector<std::vector<std::optional<double>>> values(
          rows_.size(), std::vector<std::optional<double>>(cols_.size()));
      std::vector<std::vector<std::optional<double>>> half_widths = values;
      std::optional<double> best;
      int64_t n_min = 0, n_max = 0;
      for (const auto& [rc, cell] : cells_) {
        const Accum& a = cell[k];
        auto v = a.Value(o_.aggregate);
        if (!v) continue;
        values[rc.first][rc.second] = v;
        if (o_.aggregate == Aggregate::kCi95)
          half_widths[rc.first][rc.second] = a.HalfWidth95();
        n_min = n_max == 0 ? a.n : std::min(n_min, a.n);
        n_max = std::max(n_max, a.n);
        if (!best || (o_.lower_is_better ? *v < *best : *v > *best)) best = v;
      }

      std::vector<std::string> header;
      if (two_d) {
        header.push_back(o_.rows + " \\ " + o_.cols);
        header.insert(header.end(), col_labels.begin(), col_labels.end());
      } else {
        header = {o_.rows, metrics_[k]};
      }
      std::vector<std::vector<std::string>> rows;
      std::vector<std::vector<bool>> bold;
      std::vector<std::string> best_at;
      for (size_t r = 0; r < rows_.size(); ++r) {
        std::vector<std::string> row = {row_labels[r]};
        std::vector<bool> mask = {false};
        for (size_t c = 0; c < cols_.size(); ++c) {
          const auto& v = values[r][c];
          const auto& h = half_widths[r][c];
          row.push_back(!v  ? empty
                        : h ? FormatNumber(*v, kTableDigits) + " ± " +
                                  FormatNumber(*h, kTableDigits)
                            : FormatNumber(*v, kTableDigits));
          // Ties as printed: cells the reader cannot tell apart are all best.
          const bool is_best = v && FormatNumber(*v, kTableDigits) ==
                                        FormatNumber(*best, kTableDigits);
          mask.push_back(is_best);
          if (is_best) {
            best_at.push_back(
                o_.rows + "=" + row_labels[r] +
                (two_d ? ", " + o_.cols + "=" + col_labels[c] : ""));
          }
        }
        rows.push_back(std::move(row));
        bold.push_back(std::move(mask));
      }

      if (k > 0) out += "\n";
      out += prefix + metrics_[k] + " (" + AggregateName(o_.aggregate) +
             " over " + (o_.ok_only ? "ok" : "all") + " variants; rows " +
             o_.rows + (two_d ? ", columns " + o_.cols : "") +
             "; best = " + (o_.lower_is_better ? "lowest" : "highest") + ")\n";
      if (format == TableFormat::kMarkdown) out += "\n";
      out += TextTable(header, rows, format, bold);
      if (format == TableFormat::kMarkdown) out += "\n";
      out += note + "cells: ";
      if (n_max == 0) {
        out += "no values\n";
      } else {
        out += AggregateName(o_.aggregate) + " of " +
               (n_min == n_max
                    ? std::to_string(n_max) +
                          (n_max == 1 ? " variant" : " variants") + " each"
                    : std::to_string(n_min) + " to " + std::to_string(n_max) +
                          " variants") +
               "\n";
      }
      if (format == TableFormat::kCsv && best) {
        std::string at;
        for (size_t i = 0; i < best_at.size(); ++i) {
          at += (i ? "; " : "") + best_at[i];
        }
        out +=
            "# best: " + FormatNumber(*best, kTableDigits) + " at " + at + "\n";
      }
    }
    return out;
  }

 private:
  const Json& Member(const Json& v, const std::string& base,
                     const std::string& key) const {
    auto it = v.find(key);
    if (it == v.end()) throw InputError(file_, base + "." + key, "missing");
    return *it;
  }

  std::vector<std::string> StringList(const Json& head,
                                      const std::string& key) const {
    const std::string path = "head." + key;
    const Json& list = Member(head, "head", key);
    if (!list.is_array()) {
      throw InputError(
          file_, path,
          "expected an array of strings, got " + DescribeJson(list));
    }
    std::vector<std::string> out;
    for (size_t i = 0; i < list.size(); ++i) {
      if (!list[i].is_string()) {
        throw InputError(file_, path + "." + std::to_string(i),
                         "expected a string, got " + DescribeJson(list[i]));
      }
      out.push_back(list[i].get<std::string>());
    }
    return out;
  }

  std::string file_;
  PivotOptions o_;
  std::vector<std::string> metrics_;
  bool have_head_ = false;
  std::vector<std::pair<int64_t, Json>> pending_;
  Axis rows_, cols_;
  std::map<std::pair<size_t, size_t>, std::vector<Accum>> cells_;
};

}  // namespace

Aggregate ParseAggregate(const std::string& name) {
  if (name == "mean") return Aggregate::kMean;
  if (name == "min") return Aggregate::kMin;
  if (name == "max") return Aggregate::kMax;
  if (name == "ci95") return Aggregate::kCi95;
  throw InputError(
      "--agg", "",
      "unknown aggregate \"" + name + "\" (expected mean, min, max or ci95)");
}

std::string PivotTable(const std::string& summary, const PivotOptions& o,
                       TableFormat format) {
  // Option mistakes first: they need no file.
  if (o.rows.empty()) {
    throw InputError("--rows", "", "required: a swept path or \"status\"");
  }
  if (o.cols == o.rows) {
    throw InputError("--cols", "",
                     "is the same as --rows (\"" + o.rows +
                         "\"): give another path, or none for one column");
  }

  std::string file = summary;
  std::error_code ec;
  if (fs::is_directory(summary, ec)) {
    file = (fs::path(summary) / "summary.json").string();
    if (!fs::exists(file, ec)) {
      throw InputError(summary, "",
                       "no summary.json: not a sweep folder, or the sweep "
                       "has not finished");
    }
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw InputError(file, "",
                     std::string("cannot open: ") + std::strerror(errno));
  }

  // Streamed: each variant is folded into the cells, then discarded, so a
  // large sweep's summary is never held whole.
  Pivot pivot(file, o);
  std::string top_key;
  bool in_variants = false;
  int64_t next_index = 0;
  using Event = Json::parse_event_t;
  auto callback = [&](int depth, Event event, Json& parsed) {
    if (depth == 1) {
      if (event == Event::key) {
        top_key = parsed.get<std::string>();
      } else if (event == Event::array_start && top_key == "variants") {
        in_variants = true;
      } else if (event == Event::array_end && in_variants) {
        in_variants = false;
      } else if (top_key == "head" &&
                 (event == Event::object_end || event == Event::array_end ||
                  event == Event::value)) {
        pivot.OnHead(parsed);
      }
      return true;
    }
    if (depth == 2 && in_variants &&
        (event == Event::object_end || event == Event::array_end ||
         event == Event::value)) {
      pivot.OnVariant(parsed, next_index++);
      return false;  // drop it from the document
    }
    return true;
  };
  Json top;
  try {
    top = Json::parse(in, callback);
  } catch (const Json::exception&) {
    // ReadJsonFile words syntax errors, overflowing numbers and nesting with
    // line and column: let it.
    ReadJsonFile(file);
    throw InputError(file, "", "invalid JSON");
  }
  if (!top.is_object()) {
    throw InputError(file, "(top level)",
                     "expected an object, got " + DescribeJson(top));
  }
  // A sweep's summary.json is read with its summary.csv or not at all.
  if (fs::path(file).filename() == "summary.json") VerifySummaryPair(file, top);
  pivot.Finish();
  auto variants = top.find("variants");
  if (variants == top.end()) throw InputError(file, "variants", "missing");
  if (!variants->is_array()) {
    throw InputError(file, "variants",
                     "expected an array, got " + DescribeJson(*variants));
  }
  return pivot.Render(format);
}

PivotHint ReadPivotHint(const std::string& summary) {
  std::string file = summary;
  std::error_code ec;
  if (fs::is_directory(file, ec))
    file = (fs::path(file) / "summary.json").string();
  return PivotHintOf(ReadJsonFile(file), file);
}

PivotHint PivotHintOf(const Json& doc, const std::string& file) {
  PivotHint hint;
  const Json head = doc.is_object() ? doc.value("head", Json()) : Json();
  if (!head.is_object()) throw InputError(file, "head", "missing");
  const Json paths = head.value("paths", Json::array());
  const Json metrics = head.value("metrics", Json::array());
  PivotOptions& o = hint.options;
  if (paths.is_array() && !paths.empty() && paths[0].is_string()) {
    o.rows = paths[0].get<std::string>();
    if (paths.size() > 1 && paths[1].is_string())
      o.cols = paths[1].get<std::string>();
  } else {
    o.rows = kStatusAxis;
  }
  if (metrics.is_array() && !metrics.empty()) {
    bool has_ah = false;
    for (const Json& m : metrics) has_ah = has_ah || m == "ah";
    if (has_ah) {
      o.metrics = {"ah"};
    } else if (metrics[0].is_string()) {
      o.metrics = {metrics[0].get<std::string>()};
    }
  }
  if (const auto it = head.find("pivot"); it != head.end()) {
    JsonReader r(*it, file, "head.pivot");
    o.rows = r.RequiredString("rows");
    o.cols = r.String("cols", "");
    o.metrics = r.StringArray("metrics", o.metrics);
    o.aggregate =
        ParseAggregate(r.Choice("agg", "mean", {"mean", "min", "max", "ci95"}));
    o.lower_is_better = !r.Bool("higher_is_better", false);
    o.ok_only = !r.Bool("all", false);
    hint.title = r.String("title", "");
    r.Finish();
    hint.from_sweep_file = true;
  }
  return hint;
}

}  // namespace ortholab
