// The sweep parts of the report's tables (report/report_metrics.h).
#include <algorithm>
#include <map>
#include <optional>

#include "report/report_metrics.h"
#include "report/result.h"
#include "report/table.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

const Json& Variants(const Json& summary) {
  static const Json kEmpty = Json::array();
  auto it = summary.find("variants");
  return it != summary.end() && it->is_array() ? *it : kEmpty;
}

std::vector<std::string> SweptPaths(const Json& summary) {
  std::vector<std::string> paths;
  const Json head = summary.value("head", Json::object());
  for (const Json& p : head.value("paths", Json::array())) {
    if (p.is_string()) paths.push_back(p.get<std::string>());
  }
  return paths;
}

std::string FirstMetric(const PivotHint& hint) {
  return hint.options.metrics.empty() ? "ah" : hint.options.metrics.front();
}

const Json* Metric(const Json& variant, const std::string& key) {
  auto m = variant.find("metrics");
  if (m == variant.end() || !m->is_object()) return nullptr;
  auto it = m->find(key);
  return it == m->end() ? nullptr : &*it;
}

std::string Params(const Json& variant) {
  std::string out;
  const Json params = variant.value("params", Json::object());
  for (auto it = params.begin(); it != params.end(); ++it) {
    out += (out.empty() ? "" : ", ") + it.key() + " = " + CellText(it.value());
  }
  return out;
}

// The ok variant with the best value of the pivot's first metric.
std::optional<size_t> BestVariant(const Json& summary, const PivotHint& hint) {
  const std::string key = FirstMetric(hint);
  std::optional<size_t> best;
  double best_v = 0;
  const Json& vs = Variants(summary);
  for (size_t i = 0; i < vs.size(); ++i) {
    const Json* v = Metric(vs[i], key);
    if (vs[i].value("status", "") != "ok" || !v || !v->is_number()) continue;
    const double x = v->get<double>();
    if (!best || (hint.options.lower_is_better ? x < best_v : x > best_v)) {
      best = i;
      best_v = x;
    }
  }
  return best;
}

// The link to a variant's result.json from the page; "" when the variant
// has no folder (a store's row: nothing on disk to link to).
std::string VariantHref(const fs::path& dir, const std::string& id,
                        const fs::path& page_dir) {
  const fs::path file = dir / id / "result.json";
  std::error_code ec;
  if (id.empty() || !fs::is_regular_file(file, ec)) return "";
  return UrlPath(file.lexically_relative(page_dir).generic_string());
}

// Whether every variant's value of `path` is a number.
bool NumericAxis(const Json& summary, const std::string& path) {
  const Json& vs = Variants(summary);
  for (const Json& v : vs) {
    const Json params = v.value("params", Json::object());
    auto it = params.find(path);
    if (it == params.end() || !it->is_number()) return false;
  }
  return !vs.empty();
}

}  // namespace

void SweepOverview(ReportPage* page, const Json& summary, const PivotHint& hint,
                   const fs::path& dir, const fs::path& page_dir) {
  std::map<std::string, int> statuses;
  for (const Json& v : Variants(summary))
    ++statuses[v.value("status", std::string("?"))];
  std::string counts;
  for (const auto& [status, n] : statuses)
    counts += (counts.empty() ? "" : ", ") + std::to_string(n) + " " + status;
  std::string paths;
  for (const std::string& p : SweptPaths(summary))
    paths += (paths.empty() ? "" : ", ") + p;
  page->Paragraph(std::to_string(Variants(summary).size()) +
                  " variants: " + counts + ". Swept: " + paths + ".");
  const std::optional<size_t> best = BestVariant(summary, hint);
  if (!best) return;
  const Json& v = Variants(summary)[*best];
  const std::string key = FirstMetric(hint);
  const std::string id = v.value("id", "");
  const std::string href = VariantHref(dir, id, page_dir);
  const std::string text =
      "Best variant (" +
      std::string(hint.options.lower_is_better ? "lowest " : "highest ") + key +
      " = " + CellText(*Metric(v, key)) + "): " + Params(v) + "; run ";
  if (href.empty()) {
    page->Paragraph(text + id + ".");
  } else if (page->Html()) {
    page->Raw("<p>" + HtmlEscape(text) + "<a href=\"" + HtmlEscape(href) +
              "\">" + HtmlEscape(id) + "</a>.</p>\n");
  } else {
    page->Raw(text + "[" + id + "](" + href + ").\n\n");
  }
}

std::vector<FigurePlan> SweepFigures(const Json& summary, const PivotHint& hint,
                                     const std::string& dir,
                                     const std::string& rel) {
  std::vector<std::string> axes;
  for (const std::string& a : {hint.options.rows, hint.options.cols}) {
    if (!a.empty() && a != "status") axes.push_back(a);
  }
  if (axes.empty()) axes = SweptPaths(summary);
  if (axes.size() > 2) axes.resize(2);
  const std::string metric = FirstMetric(hint);
  bool has_metric = false;
  for (const Json& v : Variants(summary))
    has_metric |= Metric(v, metric) != nullptr;
  if (axes.empty() || !has_metric) return {};
  std::string base = rel;
  std::replace(base.begin(), base.end(), '/', '_');
  FigurePlan p;
  p.file = "sweep_" + base + ".png";
  if (axes.size() == 2) {
    p.kind = "heatmap";
    p.args = {dir, "--x", axes[1], "--y", axes[0], "--metric", metric};
    if (!hint.options.lower_is_better)
      p.args.insert(p.args.end(), {"--best", "max"});
    p.caption =
        metric + " over " + axes[0] + " and " + axes[1] + ", sweep " + rel;
  } else {
    if (!NumericAxis(summary, axes[0])) return {};
    p.kind = "line";
    p.args = {dir, "--x", axes[0], "--metric", metric};
    p.caption = metric + " against " + axes[0] + ", sweep " + rel;
  }
  return {p};
}

std::string SweepTimingLine(const std::map<std::string, Json>& timings) {
  long timed = 0, over = 0;
  std::optional<double> worst_p99_us;
  for (const auto& [id, t] : timings) {
    const Json& c = Member(t, kControllerComputeKey);
    const Json& p99 = Member(c, "p99_us");
    if (!p99.is_number()) continue;
    ++timed;
    over += !OverPeriodFlag(t).empty();
    worst_p99_us = std::max(worst_p99_us.value_or(0.0), p99.get<double>());
  }
  if (timed == 0) return "";
  return "Controller compute per call (each variant's timing.json): p99 at "
         "most " +
         TimingText(Json(*worst_p99_us)) + " us; " + std::to_string(over) +
         " of " + std::to_string(timed) +
         " timed variants had calls over their control period" +
         (over > 0 ? " \xE2\x9A\xA0." : ".");
}

void SweepVariantsTable(ReportPage* page, const Json& summary,
                        const PivotHint& hint, const fs::path& dir,
                        const fs::path& page_dir,
                        const std::map<std::string, Json>& timings) {
  const Json& vs = Variants(summary);
  const std::vector<std::string> paths = SweptPaths(summary);
  // Metric columns: the pivot's, then the default ones and the rest that
  // some variant has a number for, up to 12.
  std::vector<std::string> keys = hint.options.metrics;
  if (keys.empty()) keys.push_back("ah");
  std::vector<std::string> extra = DefaultTableMetrics();
  if (!vs.empty()) {
    const Json m = vs[0].value("metrics", Json::object());
    for (auto it = m.begin(); it != m.end(); ++it) {
      if (it.key().find('.') == std::string::npos) extra.push_back(it.key());
    }
  }
  for (const std::string& k : extra) {
    if (keys.size() >= 12 ||
        std::find(keys.begin(), keys.end(), k) != keys.end())
      continue;
    for (const Json& v : vs) {
      const Json* x = Metric(v, k);
      if (x && x->is_number()) {
        keys.push_back(k);
        break;
      }
    }
  }
  std::vector<std::string> header = {"variant"};
  header.insert(header.end(), paths.begin(), paths.end());
  header.push_back("status");
  header.insert(header.end(), keys.begin(), keys.end());
  // Timing columns (from the run folders) when some variant was timed.
  const std::vector<std::pair<std::string, std::string>> timing_columns = {
      {"compute_p99_us", "p99_us"},
      {"compute_max_us", "max_us"},
      {"over_period", "over_period"}};
  const bool timed = !SweepTimingLine(timings).empty();
  if (timed) {
    for (const auto& col : timing_columns) header.push_back(col.first);
  }
  const std::optional<size_t> best = BestVariant(summary, hint);
  std::vector<std::vector<TableCell>> rows;
  for (size_t i = 0; i < vs.size(); ++i) {
    const Json& v = vs[i];
    const std::string id = v.value("id", "");
    TableCell idc{id.substr(0, 8)};
    idc.title = id;
    idc.href = VariantHref(dir, id, page_dir);
    std::vector<TableCell> row = {idc};
    const Json params = v.value("params", Json::object());
    for (const std::string& p : paths) {
      TableCell c{params.contains(p) ? CellText(params[p]) : "-"};
      if (params.contains(p) && params[p].is_number())
        c.number = params[p].get<double>();
      row.push_back(c);
    }
    TableCell st{v.value("status", "")};
    if (v.contains("message") && v["message"].is_string())
      st.title = v["message"].get<std::string>();
    row.push_back(st);
    for (const std::string& k : keys) {
      const Json* x = Metric(v, k);
      TableCell c{x ? CellText(*x) : "-"};
      if (x && x->is_number()) c.number = x->get<double>();
      if (best && *best == i && k == keys.front()) {
        c.best = true;
        c.title = "best variant";
      }
      row.push_back(c);
    }
    if (timed) {
      auto t = timings.find(id);
      static const Json kUntimed;
      const Json& compute = Member(t == timings.end() ? kUntimed : t->second,
                                   kControllerComputeKey);
      for (const auto& col : timing_columns) {
        const Json& x = Member(compute, col.second);
        TableCell c{TimingText(x)};
        if (x.is_number()) c.number = x.get<double>();
        if (t != timings.end() && col.second == "over_period")
          c.title = OverPeriodFlag(t->second);
        row.push_back(c);
      }
    }
    rows.push_back(row);
  }
  page->BeginDetails("All " + std::to_string(vs.size()) +
                     " variants (sortable, filterable)");
  page->Table(header, rows, true);
  page->EndDetails();
}

}  // namespace ortholab
