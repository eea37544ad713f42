#include "report/report_metrics.h"

#include <cmath>
#include <map>
#include <optional>
#include <set>

#include "core/text.h"
#include "report/result.h"
#include "report/table.h"

namespace ortholab {

std::string PrimarySignal(const Json& result) {
  const Json& s = Member(Member(result, "metrics"), "signal");
  if (s.is_string()) return s.get<std::string>();
  const Json& spec =
      Member(Member(Member(result, "spec"), "metrics"), "signal");
  return spec.is_string() ? spec.get<std::string>() : "";
}

namespace {

// The keys a metrics window writes, in the order the tables show them.
const std::vector<std::string>& WindowKeys() {
  static const std::vector<std::string> kKeys = {
      "overshoot_pct", "steady_error", "settling_time_s", "ah",
      "rms_error",     "max_error",    "peak_error",      "t0_s",
      "t1_s",          "scale",        "band_abs",        "samples"};
  return kKeys;
}
// Window keys that are neither shown as columns nor statistics.
const std::set<std::string>& OtherWindowKeys() {
  static const std::set<std::string> kKeys = {"windows",         "signal",
                                              "reference",       "settled",
                                              "step_metrics_na", "peak_time_s"};
  return kKeys;
}
const std::set<std::string>& StepKeys() {
  static const std::set<std::string> kKeys = {"overshoot_pct",
                                              "settling_time_s", "ah"};
  return kKeys;
}

bool IsWindowKey(const std::string& k) {
  for (const std::string& w : WindowKeys()) {
    if (w == k) return true;
  }
  return OtherWindowKeys().count(k) > 0;
}

enum class Direction { kNone, kMin, kAbs };

// Which way a column is better: errors, overshoot, settling and AH lower;
// a lag closer to 0; a statistic by its kind (an interaction force lower).
Direction DirectionOf(const std::string& key, const Json& result) {
  if (key == "overshoot_pct" || key == "steady_error" ||
      key == "settling_time_s" || key == "ah" || key == "rms_error" ||
      key == "max_error")
    return Direction::kMin;
  for (const Json& st :
       Member(Member(Member(result, "spec"), "metrics"), "stats")) {
    if (Member(st, "name") != key) continue;
    const std::string kind = st.value("stat", "");
    if (kind == "max_abs_error" || kind == "rms_error" ||
        kind == "excursion_below" || kind == "excursion_above" ||
        kind == "excursion_travel_below" || kind == "excursion_travel_above" ||
        kind == "rms_increment" || kind == "energy" ||
        kind == "mean_abs_second_difference" || kind == "band_crossings")
      return Direction::kMin;
    if (kind == "reversal_lag") return Direction::kAbs;
    const Json& signal = Member(st, "signal");
    if (kind != "min" && signal.is_string() &&
        SignalUnit(signal.get<std::string>()) == "N")
      return Direction::kMin;
    return Direction::kNone;
  }
  return Direction::kNone;
}

TableCell NumberCell(const Json* v) {
  TableCell c;
  if (v == nullptr || v->is_null()) return c;
  c.text = CellText(*v);
  if (v->is_number()) c.number = v->get<double>();
  return c;
}

// A window's metric cell: "n/a" with the reason where a step metric does
// not apply, "never settled" for an unsettled settling time.
TableCell WindowCell(const Json& window, const std::string& key) {
  const Json& v = Member(window, key);
  TableCell c = NumberCell(&v);
  const Json& na = Member(window, "step_metrics_na");
  if (v.is_null() && StepKeys().count(key) && na.is_string()) {
    c.text = "n/a";
    c.title = na.get<std::string>();
  } else if (v.is_null() && key == "settling_time_s" &&
             Member(window, "settled") == false) {
    c.text = "never settled";
  }
  return c;
}

}  // namespace

std::string CellText(const Json& v) {
  if (v.is_null()) return "-";
  if (v.is_number_float()) return FormatNumber(v.get<double>(), kTableDigits);
  if (v.is_number()) return v.dump();
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

std::string RunGroupKey(const Json& result) {
  const Json& model = Member(Member(result, "spec"), "model");
  std::string m = model.is_string() ? model.get<std::string>() : "?";
  const size_t slash = m.find_last_of('/');
  if (slash != std::string::npos) m = m.substr(slash + 1);
  const std::string signal = PrimarySignal(result);
  const std::string unit = SignalUnit(signal);
  return m + " \xC2\xB7 " + signal + (unit.empty() ? "" : " [" + unit + "]");
}

std::string RunHeadline(const Json& result) {
  const Json& m = Member(result, "metrics");
  const std::string signal = PrimarySignal(result);
  for (const char* key : {"ah", "rms_error"}) {
    const Json& v = Member(m, key);
    if (v.is_number()) return signal + " " + key + " " + CellText(v);
  }
  return signal;
}

void RunMetricsTables(ReportPage* page, const Json& result) {
  const Json& m = Member(result, "metrics");
  if (!m.is_object() || m.empty()) return;
  std::vector<std::pair<std::string, const Json*>> windows = {
      {"(primary)", &m}};
  for (auto it = Member(m, "windows").begin();
       Member(m, "windows").is_object() && it != Member(m, "windows").end();
       ++it) {
    windows.emplace_back(it.key(), &it.value());
  }
  std::vector<std::string> header = {"window", "signal", "reference"};
  std::vector<std::string> keys;
  for (const std::string& k : WindowKeys()) {
    for (const auto& w : windows) {
      if (w.second->contains(k)) {
        keys.push_back(k);
        break;
      }
    }
  }
  header.insert(header.end(), keys.begin(), keys.end());
  std::vector<std::vector<TableCell>> rows;
  for (const auto& [name, w] : windows) {
    std::vector<TableCell> row = {{name},
                                  {CellText(Member(*w, "signal"))},
                                  {CellText(Member(*w, "reference"))}};
    for (const std::string& k : keys) row.push_back(WindowCell(*w, k));
    rows.push_back(row);
  }
  page->Table(header, rows, false);
  std::vector<std::vector<TableCell>> stats;
  for (auto it = m.begin(); it != m.end(); ++it) {
    if (!IsWindowKey(it.key()))
      stats.push_back({{it.key()}, NumberCell(&it.value())});
  }
  if (!stats.empty()) page->Table({"statistic", "value"}, stats, false);
}

std::string TimingText(const Json& v) {
  return v.is_number_float() ? FormatNumber(v.get<double>(), kMessageDigits)
                             : CellText(v);
}

std::string OverPeriodFlag(const Json& timing) {
  const Json& c = Member(timing, kControllerComputeKey);
  const Json& over = Member(c, "over_period");
  if (!over.is_number_integer() || over.get<long>() <= 0) return "";
  return "\xE2\x9A\xA0 " + CellText(over) + " of " +
         CellText(Member(c, "calls")) + " controller calls over the " +
         TimingText(Member(c, "period_us")) + " us period";
}

void RunTimingTable(ReportPage* page, const Json& timing) {
  const Json& c = Member(timing, kControllerComputeKey);
  if (!c.is_object()) return;
  const std::vector<std::string> keys = {"calls",      "period_us", "p50_us",
                                         "p99_us",     "max_us",    "mean_us",
                                         "over_period"};
  std::vector<TableCell> row;
  for (const std::string& k : keys) {
    row.push_back(NumberCell(&Member(c, k)));
    if (row.back().number) row.back().text = TimingText(Member(c, k));
  }
  page->Paragraph(
      "Real-time feasibility (timing.json: the controller's compute time per "
      "call, " +
      CellText(Member(c, "clock")) +
      " around Controller::Compute, on the machine that ran it; quantiles " +
      CellText(Member(c, "quantiles")) + "):");
  page->Table(keys, {row}, false);
  const std::string flag = OverPeriodFlag(timing);
  if (flag.empty()) return;
  const std::string text =
      flag +
      ": the controller did not keep its control period on this "
      "machine.";
  if (page->Html()) {
    page->Raw("<p class=\"st-bad\">" + HtmlEscape(text) + "</p>\n");
  } else {
    page->Paragraph(text);
  }
}

void ComparisonTables(ReportPage* page,
                      const std::vector<const ResultRecord*>& runs, int level) {
  std::map<std::string, std::vector<const ResultRecord*>> groups;
  for (const ResultRecord* r : runs) {
    const std::string signal = PrimarySignal(r->result);
    const std::string unit = SignalUnit(signal);
    groups[signal + (unit.empty() ? "" : " [" + unit + "]")].push_back(r);
  }
  for (const auto& [group, members] : groups) {
    // Columns: window metrics some run has a number for, then statistics.
    std::vector<std::string> keys;
    for (const std::string& k : DefaultTableMetrics()) {
      for (const ResultRecord* r : members) {
        const Json* v = FindResultValue(r->result, k);
        if (v && v->is_number()) {
          keys.push_back(k);
          break;
        }
      }
    }
    std::set<std::string> seen;
    std::vector<std::string> stats;
    for (const ResultRecord* r : members) {
      const Json& m = Member(r->result, "metrics");
      for (auto it = m.begin(); m.is_object() && it != m.end(); ++it) {
        if (!IsWindowKey(it.key()) && it->is_number() &&
            seen.insert(it.key()).second)
          stats.push_back(it.key());
      }
    }
    keys.insert(keys.end(), stats.begin(), stats.end());
    std::vector<std::string> header = {"run", "status"};
    std::vector<Direction> dirs;
    for (const std::string& k : keys) {
      Direction d = DirectionOf(k, members.front()->result);
      dirs.push_back(d);
      header.push_back(k + (d == Direction::kMin   ? " \xE2\x86\x93"
                            : d == Direction::kAbs ? " |\xE2\x86\x93|"
                                                   : ""));
    }
    std::vector<std::vector<TableCell>> rows;
    for (const ResultRecord* r : members) {
      TableCell id{r->id};
      id.href = "#" + AnchorId("run", r->id);
      std::vector<TableCell> row = {id, {r->result.value("status", "")}};
      for (const std::string& k : keys) {
        row.push_back(WindowCell(Member(r->result, "metrics"), k));
        if (row.back().text.empty())
          row.back() = NumberCell(FindResultValue(r->result, k));
      }
      rows.push_back(row);
    }
    // The best per column, among ok runs, when two or more have a number.
    for (size_t c = 0; c < keys.size(); ++c) {
      if (dirs[c] == Direction::kNone) continue;
      std::optional<double> best;
      int count = 0;
      auto score = [&](double v) {
        return dirs[c] == Direction::kAbs ? std::fabs(v) : v;
      };
      for (size_t r = 0; r < rows.size(); ++r) {
        const auto& n = rows[r][2 + c].number;
        if (!n || members[r]->result.value("status", "") != "ok") continue;
        ++count;
        if (!best || score(*n) < *best) best = score(*n);
      }
      if (count < 2) continue;
      for (size_t r = 0; r < rows.size(); ++r) {
        const auto& n = rows[r][2 + c].number;
        if (n && members[r]->result.value("status", "") == "ok" &&
            score(*n) == *best) {
          rows[r][2 + c].best = true;
          rows[r][2 + c].title = "best in " + group;
        }
      }
    }
    page->Heading(level,
                  group + " (" + std::to_string(members.size()) + " run(s))");
    page->Table(header, rows, members.size() > 6);
  }
}

std::vector<std::string> TuningRow(const Json& b, const std::string& where) {
  std::string params;
  for (auto it = Member(b, "params").begin();
       Member(b, "params").is_object() && it != Member(b, "params").end();
       ++it) {
    params +=
        (params.empty() ? "" : ", ") + it.key() + " = " + CellText(it.value());
  }
  std::string scenarios;
  for (const Json& s : Member(b, "scenarios")) {
    const Json name = s.is_object() ? s.value("name", Json()) : s;
    scenarios += (scenarios.empty() ? "" : ", ") + CellText(name);
  }
  return {where,
          CellText(b.value("objective_spec", Json())) + " (" +
              CellText(b.value("aggregate", Json())) + " over " + scenarios +
              ")",
          CellText(Member(Member(b, "start"), "objective")),
          CellText(b.value("objective", Json())), params};
}

}  // namespace ortholab
