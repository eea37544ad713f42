#include "report/table.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <utility>

#include "core/error.h"
#include "core/text.h"
#include "report/result.h"

namespace ortholab {
namespace {

struct Cell {
  bool present = false;          // false for null or missing
  std::string text;              // unescaped
  std::optional<double> number;  // set for numeric values
  bool bold = false;
};

// Timing cells keep whole microseconds up to 999999 (a period of 10000 us
// is not "1e+04").
constexpr int kTimingDigits = 6;

Cell MakeCell(const Json* v, int digits = kTableDigits) {
  Cell c;
  if (v == nullptr || v->is_null()) return c;
  c.present = true;
  if (v->is_number_integer()) {
    c.text = v->dump();
    c.number = v->get<double>();
  } else if (v->is_number()) {
    c.number = v->get<double>();
    c.text = FormatNumber(*c.number, digits);
  } else if (v->is_string()) {
    c.text = v->get<std::string>();
  } else {
    c.text = v->dump();
  }
  return c;
}

std::string OneLine(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  return s;
}

std::string CsvEscape(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + "\"";
}

std::string LatexEscape(const std::string& s) {
  std::string out;
  for (char ch : OneLine(s)) {
    switch (ch) {
      case '\\':
        out += "\\textbackslash{}";
        break;
      case '~':
        out += "\\textasciitilde{}";
        break;
      case '^':
        out += "\\textasciicircum{}";
        break;
      case '{':
      case '}':
      case '$':
      case '&':
      case '#':
      case '_':
      case '%':
        out += '\\';
        out += ch;
        break;
      default:
        out += ch;
    }
  }
  return out;
}

std::string Join(const std::vector<std::string>& cells,
                 const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < cells.size(); ++i) {
    if (i > 0) out += sep;
    out += cells[i];
  }
  return out;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Rows are compared only with rows of the same primary signal (and so unit).
std::string GroupOf(const ResultRecord& r) {
  const Json* s = FindResultValue(r.result, "signal");
  return s && s->is_string() ? s->get<std::string>() : "";
}

std::string StatusOf(const ResultRecord& r) {
  auto it = r.result.find("status");
  return it != r.result.end() && it->is_string() ? it->get<std::string>() : "";
}

}  // namespace

TableFormat ParseTableFormat(const std::string& name) {
  if (name == "markdown" || name == "md") return TableFormat::kMarkdown;
  if (name == "csv") return TableFormat::kCsv;
  if (name == "latex" || name == "tex") return TableFormat::kLatex;
  throw InputError("--format", "",
                   "unknown table format \"" + name +
                       "\" (expected markdown, csv or latex)");
}

std::string SignalUnit(const std::string& s) {
  static const std::vector<std::pair<std::string, std::string>> kSuffixes = {
      {"_radps", "rad/s"}, {"_Npm", "N/m"}, {"_Nm", "N m"}, {"_rad", "rad"},
      {"_mps", "m/s"},     {"_N", "N"},     {"_m", "m"},    {"_s", "s"}};
  for (const auto& [suffix, unit] : kSuffixes) {
    if (EndsWith(s, suffix)) return unit;
  }
  if (s.find("force") != std::string::npos) return "N";
  auto digits_after = [&](const std::string& prefix) {
    return s.size() > prefix.size() && s.rfind(prefix, 0) == 0 &&
           s.find_first_not_of("0123456789", prefix.size()) ==
               std::string::npos;
  };
  auto starts = [&](const char* prefix) { return s.rfind(prefix, 0) == 0; };
  if (digits_after("qd")) return "rad/s";
  if (digits_after("q")) return "rad";
  // Joint channels: a hinge's are rad, rad/s; a slide's m, m/s. The name
  // does not say which joint it is.
  if (starts("qpos.")) return "rad or m";
  if (starts("qvel.")) return "rad/s or m/s";
  // An actuator's control: its own unit (N m for a motor of gear 1).
  if (starts("u.")) return "ctrl";
  if (s.find("torque") != std::string::npos || starts("mpc.tau_") ||
      (starts("jt") && s.find('_') != std::string::npos))
    return "N m";
  if (s.find("_pos_") != std::string::npos) return "m";
  return "";
}

const std::vector<std::string>& DefaultTableMetrics() {
  static const std::vector<std::string> kDefault = {
      "overshoot_pct", "steady_error", "settling_time_s", "ah",
      "rms_error",     "max_error"};
  return kDefault;
}

std::string MarkdownEscape(const std::string& s) {
  const std::string line = OneLine(s);
  std::string out;
  for (size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    // A backslash escapes only ASCII punctuation: before anything else it
    // is itself (a lone one, as in "kd \ xi1", stays).
    const bool escape =
        ch == '\\' ? i + 1 < line.size() &&
                         std::ispunct(static_cast<unsigned char>(line[i + 1]))
                   : IsMarkdownEscaped(ch);
    if (escape) out += '\\';
    out += ch;
  }
  return out;
}

std::string MarkdownTable(const std::vector<std::string>& header,
                          const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::vector<std::string>> all;
  all.reserve(rows.size() + 1);
  all.push_back(header);
  for (const auto& r : rows) all.push_back(r);
  std::vector<size_t> width(header.size(), 3);
  for (auto& row : all) {
    ORTHOLAB_CHECK(row.size() == header.size(), "ragged Markdown table");
    for (size_t c = 0; c < row.size(); ++c) {
      row[c] = MarkdownEscape(row[c]);
      width[c] = std::max(width[c], row[c].size());
    }
  }
  auto line = [&](const std::vector<std::string>& row) {
    std::string out = "|";
    for (size_t c = 0; c < row.size(); ++c) {
      out += " " + row[c] + std::string(width[c] - row[c].size(), ' ') + " |";
    }
    return out + "\n";
  };
  std::string out = line(all[0]);
  out += "|";
  for (size_t c = 0; c < header.size(); ++c) {
    out += " " + std::string(width[c], '-') + " |";
  }
  out += "\n";
  for (size_t r = 1; r < all.size(); ++r) out += line(all[r]);
  return out;
}

const std::vector<TimingColumn>& TimingTableColumns() {
  static const std::vector<TimingColumn> kColumns = {
      {"compute_p50_us", "controller_compute.p50_us"},
      {"compute_p99_us", "controller_compute.p99_us"},
      {"compute_max_us", "controller_compute.max_us"},
      {"period_us", "controller_compute.period_us"},
      {"over_period", "controller_compute.over_period"},
      {"realtime_factor", "realtime_factor"}};
  return kColumns;
}

std::string ResultsTable(const std::vector<ResultRecord>& records,
                         const std::vector<std::string>& metric_keys,
                         TableFormat format, bool timing) {
  const std::vector<std::string>& keys =
      metric_keys.empty() ? DefaultTableMetrics() : metric_keys;
  for (size_t k = 0; k < keys.size(); ++k) {
    ValidateResultKey(keys[k], "--metrics", std::to_string(k));
  }

  // cells[row][column], metric columns only.
  std::vector<std::vector<Cell>> cells(records.size());
  for (size_t r = 0; r < records.size(); ++r) {
    for (const auto& key : keys) {
      cells[r].push_back(MakeCell(FindResultValue(records[r].result, key)));
    }
  }
  // Best (smallest) number per column and primary signal among the ok rows.
  std::vector<std::string> group(records.size());
  for (size_t r = 0; r < records.size(); ++r) group[r] = GroupOf(records[r]);
  for (size_t c = 0; c < keys.size(); ++c) {  // the metrics, not timing
    std::map<std::string, double> best;
    for (size_t r = 0; r < records.size(); ++r) {
      const auto& n = cells[r][c].number;
      if (StatusOf(records[r]) != "ok" || !n) continue;
      auto it = best.find(group[r]);
      if (it == best.end() || *n < it->second) best[group[r]] = *n;
    }
    for (size_t r = 0; r < records.size(); ++r) {
      const auto& n = cells[r][c].number;
      if (StatusOf(records[r]) == "ok" && n && *n == best.at(group[r])) {
        cells[r][c].bold = true;
      }
    }
  }

  std::vector<std::string> header = {"id", "status"};
  header.insert(header.end(), keys.begin(), keys.end());
  if (timing) {
    for (size_t r = 0; r < records.size(); ++r) {
      const Json t = RecordTiming(records[r]);
      for (const TimingColumn& col : TimingTableColumns())
        cells[r].push_back(
            MakeCell(FindResultValue(t, col.key), kTimingDigits));
    }
    for (const TimingColumn& col : TimingTableColumns())
      header.push_back(col.header);
  }

  if (format == TableFormat::kCsv) {
    std::vector<std::string> h;
    for (const auto& s : header) h.push_back(CsvEscape(s));
    std::string out = Join(h, ",") + "\n";
    for (size_t r = 0; r < records.size(); ++r) {
      std::vector<std::string> row = {CsvEscape(records[r].id),
                                      CsvEscape(StatusOf(records[r]))};
      for (const auto& cell : cells[r]) row.push_back(CsvEscape(cell.text));
      out += Join(row, ",") + "\n";
    }
    return out;
  }

  if (format == TableFormat::kMarkdown) {
    std::vector<std::vector<std::string>> rows;
    for (size_t r = 0; r < records.size(); ++r) {
      std::vector<std::string> row = {records[r].id, StatusOf(records[r])};
      for (const auto& cell : cells[r]) {
        if (!cell.present) {
          row.push_back("-");
        } else {
          row.push_back(cell.bold ? "**" + cell.text + "**" : cell.text);
        }
      }
      rows.push_back(std::move(row));
    }
    return MarkdownTable(header, rows);
  }

  // LaTeX.
  std::string out = "\\begin{tabular}{ll" +
                    std::string(header.size() - 2, 'r') + "}\n\\hline\n";
  std::vector<std::string> h;
  for (const auto& s : header) h.push_back(LatexEscape(s));
  out += Join(h, " & ") + " \\\\\n\\hline\n";
  for (size_t r = 0; r < records.size(); ++r) {
    std::vector<std::string> row = {LatexEscape(records[r].id),
                                    LatexEscape(StatusOf(records[r]))};
    for (const auto& cell : cells[r]) {
      if (!cell.present) {
        row.push_back("-");
      } else {
        std::string t = LatexEscape(cell.text);
        row.push_back(cell.bold ? "\\textbf{" + t + "}" : t);
      }
    }
    out += Join(row, " & ") + " \\\\\n";
  }
  out += "\\hline\n\\end{tabular}\n";
  return out;
}

std::string TextTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows,
                      TableFormat format) {
  if (format == TableFormat::kMarkdown) return MarkdownTable(header, rows);
  if (format == TableFormat::kCsv) {
    auto line = [](const std::vector<std::string>& cells) {
      std::vector<std::string> e;
      for (const auto& c : cells) e.push_back(CsvEscape(c));
      return Join(e, ",") + "\n";
    };
    std::string out = line(header);
    for (const auto& r : rows) out += line(r);
    return out;
  }
  auto line = [](const std::vector<std::string>& cells) {
    std::vector<std::string> e;
    for (const auto& c : cells) e.push_back(LatexEscape(c));
    return Join(e, " & ") + " \\\\\n";
  };
  std::string out = "\\begin{tabular}{l" + std::string(header.size() - 1, 'r') +
                    "}\n\\hline\n" + line(header) + "\\hline\n";
  for (const auto& r : rows) out += line(r);
  return out + "\\hline\n\\end{tabular}\n";
}

std::string TextTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows,
                      TableFormat format,
                      const std::vector<std::vector<bool>>& bold) {
  ORTHOLAB_CHECK(bold.empty() || bold.size() == rows.size(),
                 "bold mask does not match the rows");
  auto is_bold = [&](size_t r, size_t c) {
    if (bold.empty()) return false;
    ORTHOLAB_CHECK(bold[r].size() == rows[r].size(),
                   "bold mask does not match a row");
    return static_cast<bool>(bold[r][c]);
  };
  if (format == TableFormat::kCsv) return TextTable(header, rows, format);
  if (format == TableFormat::kMarkdown) {
    // MarkdownTable escapes only '|', so the markers survive.
    std::vector<std::vector<std::string>> marked = rows;
    for (size_t r = 0; r < marked.size(); ++r) {
      for (size_t c = 0; c < marked[r].size(); ++c) {
        if (is_bold(r, c)) marked[r][c] = "**" + marked[r][c] + "**";
      }
    }
    return MarkdownTable(header, marked);
  }
  // LaTeX: escape first, then wrap, so the macro itself is not escaped.
  auto line = [](const std::vector<std::string>& cells) {
    return Join(cells, " & ") + " \\\\\n";
  };
  std::vector<std::string> h;
  for (const auto& c : header) h.push_back(LatexEscape(c));
  std::string out = "\\begin{tabular}{l" + std::string(header.size() - 1, 'r') +
                    "}\n\\hline\n" + line(h) + "\\hline\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    std::vector<std::string> e;
    for (size_t c = 0; c < rows[r].size(); ++c) {
      std::string t = LatexEscape(rows[r][c]);
      e.push_back(is_bold(r, c) ? "\\textbf{" + t + "}" : t);
    }
    out += line(e);
  }
  return out + "\\hline\n\\end{tabular}\n";
}

}  // namespace ortholab
