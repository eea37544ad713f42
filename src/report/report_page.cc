#include "report/report_page.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "core/paths.h"
#include "core/text.h"
#include "ortholab_version.h"
#include "report/paper_table.h"
#include "report/pivot.h"
#include "report/results_dir.h"
#include "report/table.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Inline Markdown to HTML: escapes, **bold** to <strong>, \| to |.
std::string InlineHtml(const std::string& md) {
  std::string plain;
  for (size_t i = 0; i < md.size(); ++i) {
    if (md[i] == '\\' && i + 1 < md.size() && md[i + 1] == '|') {
      plain += '|';
      ++i;
    } else {
      plain += md[i];
    }
  }
  std::string out;
  bool open = false;
  size_t i = 0;
  while (i < plain.size()) {
    if (plain.compare(i, 2, "**") == 0 &&
        (open || plain.find("**", i + 2) != std::string::npos)) {
      out += open ? "</strong>" : "<strong>";
      open = !open;
      i += 2;
    } else {
      out += HtmlEscape(std::string(1, plain[i]));
      ++i;
    }
  }
  return out;
}

// Cells of one pipe-table row "| a | b \| c |".
std::vector<std::string> PipeCells(const std::string& line) {
  std::vector<std::string> cells;
  std::string t(Trim(line));
  if (!t.empty() && t.front() == '|') t.erase(0, 1);
  if (!t.empty() && t.back() == '|' &&
      !(t.size() > 1 && t[t.size() - 2] == '\\'))
    t.pop_back();
  std::string cell;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] == '\\' && i + 1 < t.size() && t[i + 1] == '|') {
      cell += "\\|";
      ++i;
    } else if (t[i] == '|') {
      cells.emplace_back(Trim(cell));
      cell.clear();
    } else {
      cell += t[i];
    }
  }
  cells.emplace_back(Trim(cell));
  return cells;
}

std::vector<std::string> Lines(const std::string& s) {
  std::vector<std::string> lines;
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// Markdown of the kind the table functions print (headings, paragraphs, pipe
// tables) as HTML; headings are moved down by `shift` levels.
std::string MarkdownToHtml(const std::string& md, int shift) {
  std::string out;
  std::vector<std::string> lines = Lines(md);
  for (size_t i = 0; i < lines.size();) {
    const std::string line(Trim(lines[i]));
    if (line.empty()) {
      ++i;
    } else if (line.front() == '|') {
      out += "<table>\n";
      bool header = true;
      for (; i < lines.size() && !Trim(lines[i]).empty() &&
             Trim(lines[i]).front() == '|';
           ++i) {
        std::vector<std::string> cells = PipeCells(lines[i]);
        bool rule = true;
        for (const auto& c : cells) {
          if (c.find_first_not_of("-: ") != std::string::npos) rule = false;
        }
        if (rule) continue;
        out += "<tr>";
        for (const auto& c : cells) {
          const char* tag = header ? "th" : "td";
          out +=
              std::string("<") + tag + ">" + InlineHtml(c) + "</" + tag + ">";
        }
        out += "</tr>\n";
        header = false;
      }
      out += "</table>\n";
    } else if (line.front() == '#') {
      size_t level = line.find_first_not_of('#');
      if (level == std::string::npos) level = line.size();
      int h = std::min(6, static_cast<int>(level) + shift);
      out += "<h" + std::to_string(h) + ">" +
             InlineHtml(std::string(Trim(line.substr(level)))) + "</h" +
             std::to_string(h) + ">\n";
      ++i;
    } else {
      std::string text;
      for (; i < lines.size() && !Trim(lines[i]).empty() &&
             Trim(lines[i]).front() != '|' && Trim(lines[i]).front() != '#';
           ++i) {
        if (!text.empty()) text += " ";
        text += Trim(lines[i]);
      }
      out += "<p>" + InlineHtml(text) + "</p>\n";
    }
  }
  return out;
}

// Markdown with every heading moved down by `shift` levels.
std::string ShiftHeadings(const std::string& md, int shift) {
  std::string out;
  for (const std::string& line : Lines(md)) {
    if (!line.empty() && line.front() == '#') {
      out += std::string(shift, '#');
    }
    out += line + "\n";
  }
  return out;
}

// The page as a sequence of blocks, rendered in either format.
class Page {
 public:
  explicit Page(ReportFormat format) : format_(format) {}

  void Heading(int level, const std::string& text) {
    if (Html()) {
      std::string h = std::to_string(level);
      out_ += "<h" + h + ">" + HtmlEscape(text) + "</h" + h + ">\n";
    } else {
      out_ += std::string(level, '#') + " " + text + "\n\n";
    }
  }
  // Plain text (escaped in HTML); `code` parts are not supported.
  void Paragraph(const std::string& text) {
    if (Html()) {
      out_ += "<p>" + HtmlEscape(text) + "</p>\n";
    } else {
      out_ += text + "\n\n";
    }
  }
  // Markdown from the table functions; headings moved down by `shift`.
  void Markdown(const std::string& md, int shift) {
    if (Html()) {
      out_ += MarkdownToHtml(md, shift);
    } else {
      out_ += ShiftHeadings(md, shift);
      if (!md.empty() && md.back() != '\n') out_ += "\n";
      out_ += "\n";
    }
  }
  void CollapsedJson(const std::string& summary, const std::string& json) {
    if (Html()) {
      out_ += "<details><summary>" + HtmlEscape(summary) + "</summary><pre>" +
              HtmlEscape(json) + "</pre></details>\n";
    } else {
      out_ += summary + ":\n\n```json\n" + json;
      if (!json.empty() && json.back() != '\n') out_ += "\n";
      out_ += "```\n\n";
    }
  }
  void Image(const std::string& src, const std::string& alt) {
    if (Html()) {
      out_ += "<p><img src=\"" + HtmlEscape(src) + "\" alt=\"" +
              HtmlEscape(alt) + "\"></p>\n";
    } else {
      out_ += "![" + alt + "](" + src + ")\n\n";
    }
  }
  void Raw(const std::string& s) { out_ += s; }
  bool Html() const { return format_ == ReportFormat::kHtml; }
  const std::string& str() const { return out_; }

 private:
  ReportFormat format_;
  std::string out_;
};

std::string CellText(const Json& v) {
  if (v.is_null()) return "-";
  if (v.is_number_float()) return FormatNumber(v.get<double>());
  if (v.is_number()) return v.dump();
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// Leaf values of `j` under dotted keys, in key order.
void Flatten(const Json& j, const std::string& prefix,
             std::vector<std::vector<std::string>>* rows) {
  if (j.is_object() && !j.empty()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      Flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(),
              rows);
    }
    return;
  }
  rows->push_back({prefix, CellText(j)});
}

// Runs a shell command; returns its exit status and combined output.
int RunCommand(const std::string& command, std::string* output) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) output->append(buf, n);
  return ::pclose(pipe);
}

std::string FirstLine(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  return line.empty() ? "no output" : line;
}

std::string PaperName(const std::string& dir) {
  fs::path p = fs::path(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

}  // namespace

ReportFormat ParseReportFormat(const std::string& name,
                               const std::string& out) {
  if (name.empty()) {
    return fs::path(out).extension() == ".md" ? ReportFormat::kMarkdown
                                              : ReportFormat::kHtml;
  }
  if (name == "html") return ReportFormat::kHtml;
  if (name == "md" || name == "markdown") return ReportFormat::kMarkdown;
  throw InputError("--format", "",
                   "unknown report format '" + name + "' (html or md)");
}

std::string BuildReportPage(const ReportOptions& o) {
  if (o.out.empty()) throw InputError("--out", "", "an output file is needed");
  if (!fs::is_directory(o.results_dir)) {
    throw InputError(o.results_dir, "", "results folder not found");
  }
  std::vector<ResultRecord> records = CollectResults({o.results_dir});
  if (records.empty()) {
    throw InputError(o.results_dir, "", "no result.json found in the folder");
  }
  for (const std::string& dir : o.paper_dirs) {
    if (!HasPaperTables(dir)) {
      throw InputError(dir, "--paper", "no paper_tables.json in the folder");
    }
  }

  std::string script = o.plot_script;
  if (script.empty()) {
    const std::string data = DataDir();
    if (!data.empty()) script = data + "/scripts/plot";
  }
  const std::string python =
      o.python.empty() ? std::string("/usr/bin/python3") : o.python;
  const bool can_plot = o.plots && ::access(python.c_str(), X_OK) == 0 &&
                        ::access(script.c_str(), X_OK) == 0;
  const fs::path page_dir = fs::path(o.out).parent_path();
  const fs::path figures_dir = page_dir / "figures";

  Page page(o.format);
  if (page.Html()) {
    page.Raw(
        "<!DOCTYPE html>\n<html>\n<head>\n<meta charset=\"utf-8\">\n"
        "<title>ortholab report: " +
        HtmlEscape(o.results_dir) +
        "</title>\n<style>\nbody{font-family:sans-serif;max-width:80em;"
        "margin:auto;padding:1em}\ntable{border-collapse:collapse;margin:"
        "0.5em 0}\nth,td{border:1px solid #ccc;padding:2px 6px;text-align:"
        "left}\npre{background:#f6f6f6;padding:0.5em;overflow:auto}\nimg{"
        "max-width:100%}\n</style>\n</head>\n<body>\n");
  }
  page.Heading(1, "ortholab report: " + o.results_dir);
  std::string note = "Generated by ortholab " + std::string(ORTHOLAB_VERSION) +
                     " from " + std::to_string(records.size()) +
                     " result(s) under " + o.results_dir +
                     ". The page holds no timestamps: the same results give "
                     "the same page.";
  if (!o.plots) {
    note += " Figures were not drawn (--no-plots).";
  } else if (!can_plot) {
    note +=
        " Figures were left out: " + python + " or " + script + " is missing.";
  }
  page.Paragraph(note);

  page.Heading(2, "Comparison");
  page.Markdown(ResultsTable(records, {}, TableFormat::kMarkdown), 2);

  for (const std::string& dir : o.paper_dirs) {
    const std::string name = PaperName(dir);
    const fs::path sub = fs::path(o.results_dir) / name;
    const std::string results =
        fs::is_directory(sub) ? sub.string() : o.results_dir;
    page.Heading(2, "Paper tables: " + name);
    page.Markdown(PaperTables(dir, {results}, TableFormat::kMarkdown), 2);
  }

  if (!o.tune_dirs.empty()) {
    // Each tuning: where, objective, start -> best, and the best parameters.
    std::vector<std::vector<std::string>> rows;
    for (const std::string& dir : o.tune_dirs) {
      if (!fs::is_directory(dir))
        throw InputError(dir, "--tune", "folder not found");
      std::vector<std::string> files;
      for (const auto& e : fs::recursive_directory_iterator(dir)) {
        if (e.path().filename() == "best.json")
          files.push_back(e.path().string());
      }
      std::sort(files.begin(), files.end());
      if (files.empty())
        throw InputError(dir, "--tune", "no best.json in the folder");
      for (const std::string& f : files) {
        Json b = ReadJsonFile(f);
        std::string params;
        if (b.contains("params") && b["params"].is_object()) {
          for (auto it = b["params"].begin(); it != b["params"].end(); ++it) {
            params += (params.empty() ? "" : ", ") + it.key() + " = " +
                      CellText(it.value());
          }
        }
        std::string scenarios;
        if (b.contains("scenarios") && b["scenarios"].is_array()) {
          for (const auto& s : b["scenarios"]) {
            const Json name = s.is_object() ? s.value("name", Json()) : s;
            scenarios += (scenarios.empty() ? "" : ", ") + CellText(name);
          }
        }
        const Json start = b.value("start", Json::object());
        rows.push_back(
            {fs::path(f).parent_path().lexically_relative(dir).string(),
             CellText(b.value("objective_spec", Json())) + " (" +
                 CellText(b.value("aggregate", Json())) + " over " + scenarios +
                 ")",
             CellText(start.value("objective", Json())),
             CellText(b.value("objective", Json())), params});
      }
    }
    page.Heading(2, "Tuning");
    page.Markdown(
        MarkdownTable(
            {"tuning", "objective", "start", "best", "best parameters"}, rows),
        2);
  }

  // Each sweep under the results: its status counts and its pivot (the
  // sweep file's own `pivot`, else the first two swept paths).
  std::vector<fs::path> summaries;
  for (auto it = fs::recursive_directory_iterator(o.results_dir);
       it != fs::recursive_directory_iterator(); ++it) {
    if (it->path().filename() == "summary.json" && it->is_regular_file() &&
        fs::is_regular_file(it->path().parent_path() / "sweep.json"))
      summaries.push_back(it->path());
  }
  std::sort(summaries.begin(), summaries.end());
  if (!summaries.empty()) page.Heading(2, "Sweeps");
  for (const fs::path& summary : summaries) {
    const std::string rel =
        fs::relative(summary.parent_path(), o.results_dir).generic_string();
    const Json doc = ReadJsonFile(summary.string());
    PivotHint hint = PivotHintOf(doc, summary.string());
    page.Heading(3, "Sweep: " + rel +
                        (hint.title.empty() ? "" : " (" + hint.title + ")"));
    std::map<std::string, int> statuses;
    for (const Json& v : doc.value("variants", Json::array()))
      ++statuses[v.value("status", std::string("?"))];
    std::string counts;
    for (const auto& [status, n] : statuses)
      counts += (counts.empty() ? "" : ", ") + std::to_string(n) + " " + status;
    page.Paragraph(std::to_string(doc.value("variants", Json::array()).size()) +
                   " variants: " + counts + ".");
    page.Markdown(
        PivotTable(summary.string(), hint.options, TableFormat::kMarkdown), 4);
  }

  page.Heading(2, "Runs");
  for (const ResultRecord& r : records) {
    const Json& res = r.result;
    page.Heading(3, r.id);
    std::string status = res.value("status", "");
    std::string message = res.contains("message") && res["message"].is_string()
                              ? res["message"].get<std::string>()
                              : "";
    page.Paragraph("Experiment: " + res.value("experiment", "") +
                   ". Status: " + status +
                   (message.empty() ? "" : " (" + message + ")") + ".");
    if (res.contains("versions") && res["versions"].is_object()) {
      std::string v;
      for (auto it = res["versions"].begin(); it != res["versions"].end();
           ++it) {
        if (!v.empty()) v += ", ";
        v += it.key() + " " + CellText(it.value());
      }
      page.Paragraph("Versions: " + v + ".");
    }
    std::vector<std::vector<std::string>> rows;
    Flatten(res["metrics"], "", &rows);
    if (!rows.empty() && !(rows.size() == 1 && rows[0][0].empty())) {
      page.Markdown(MarkdownTable({"metric", "value"}, rows), 3);
    }
    if (res.contains("spec")) {
      page.CollapsedJson("Resolved spec", res["spec"].dump(2) + "\n");
    }
    if (!can_plot || !fs::is_regular_file(fs::path(r.dir) / "trace.csv")) {
      continue;
    }
    std::string file = r.id;
    for (char& c : file) {
      if (c == '/') c = '_';
    }
    file += ".png";
    std::error_code ec;
    fs::create_directories(figures_dir, ec);
    const fs::path png = figures_dir / file;
    std::string output;
    int rc = RunCommand(ShellQuote(script) + " force " + ShellQuote(r.dir) +
                            " --out " + ShellQuote(png.string()),
                        &output);
    if (rc == 0 && fs::is_regular_file(png) && fs::file_size(png) > 0) {
      page.Image("figures/" + file, "force tracking of " + r.id);
    } else {
      page.Paragraph("The force-tracking figure could not be drawn: " +
                     FirstLine(output));
    }
  }
  if (page.Html()) page.Raw("</body>\n</html>\n");
  return page.str();
}

void WriteReport(const ReportOptions& o) {
  WriteFileAtomic(o.out, BuildReportPage(o));
}

}  // namespace ortholab
