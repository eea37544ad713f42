#include "report/report_page.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <utility>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "core/paths.h"
#include "ortholab_version.h"
#include "report/pivot.h"
#include "report/report_figures.h"
#include "report/report_html.h"
#include "report/report_identify.h"
#include "report/report_metrics.h"
#include "report/report_robust.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "report/table.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

std::string PaperName(const std::string& dir) {
  fs::path p = fs::path(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

bool Under(const std::string& path, const std::string& dir) {
  const std::string d = fs::path(dir).lexically_normal().generic_string();
  const std::string p = fs::path(path).lexically_normal().generic_string();
  return p.size() > d.size() && p.compare(0, d.size(), d) == 0 &&
         p[d.size()] == '/';
}

bool AtOrUnder(const std::string& path, const std::string& dir) {
  return fs::path(path).lexically_normal() ==
             fs::path(dir).lexically_normal() ||
         Under(path, dir);
}

// "a/b" -> "a_b": a figure's file name from a folder's relative path.
std::string FlatName(std::string rel) {
  std::replace(rel.begin(), rel.end(), '/', '_');
  return rel;
}

// What the page draws and where it links to.
struct Context {
  const ReportOptions& o;
  fs::path page_dir;
  bool can_plot = false;
  FigureDrawer drawer;
  // The demo's own figures (PNG files at the top of the results folder),
  // each shown once, in the first study whose key prefixes its name.
  std::vector<fs::path> loose_figures;
  std::set<std::string> shown;

  // The figure files drawn so far, each with the figure it holds.
  std::map<std::string, std::string> figure_owner;
  // Every verified result, by its folder (lexically normal).
  std::map<std::string, const ResultRecord*> by_dir;

  // A sweep's variants' timing.json (those that belong to their verified
  // result), by variant id.
  std::map<std::string, Json> SweepTimings(const Json& summary,
                                           const fs::path& dir) const {
    std::map<std::string, Json> out;
    for (const Json& v : Member(summary, "variants")) {
      const Json& id = Member(v, "id");
      if (!id.is_string()) continue;
      auto r = by_dir.find(
          (dir / id.get<std::string>()).lexically_normal().string());
      if (r == by_dir.end()) continue;
      Json t = RecordTiming(*r->second);
      if (!t.is_null()) out[id.get<std::string>()] = std::move(t);
    }
    return out;
  }

  // A path relative to the page, '/'-separated, URL-encoded.
  std::string Href(const fs::path& p) const {
    return UrlPath(fs::path(p).lexically_relative(page_dir).generic_string());
  }
  // Draws a figure; the image, or a line saying why it is missing. Two
  // figures whose names map to one file (runs "a_b" and "a/b") get distinct
  // files: the later one's name gains its figure's checksum.
  void Figure(ReportPage* page, FigurePlan plan) {
    std::string owner = plan.kind;
    for (const std::string& a : plan.args) owner += "\n" + a;
    for (int n = 0;; ++n) {
      auto [it, added] = figure_owner.emplace(plan.file, owner);
      if (added || it->second == owner) break;
      const std::string stem = fs::path(plan.file).stem().string();
      plan.file = stem + "-" +
                  Fnv1a64Hex(owner + std::to_string(n)).substr(0, 8) + ".png";
    }
    const std::string why = drawer.Draw(plan);
    if (why.empty()) {
      page->Image(UrlPath("figures/" + plan.file), plan.caption, plan.caption);
    } else {
      page->Paragraph("The " + plan.caption +
                      " figure could not be drawn: " + why);
    }
  }
  // The loose figures whose file name starts with `key`.
  void LooseFigures(ReportPage* page, const std::string& key) {
    for (const fs::path& f : loose_figures) {
      const std::string name = f.filename().string();
      if (shown.count(name) || (!key.empty() && name.rfind(key, 0) != 0))
        continue;
      shown.insert(name);
      page->Image(Href(f), f.stem().string(), name);
    }
  }
};

void BeginFigures(ReportPage* page) {
  if (page->Html()) page->Raw("<div class=\"figs\">\n");
}
void EndFigures(ReportPage* page) {
  if (page->Html()) page->Raw("</div>\n");
}

std::string StatusText(const Json& res) {
  std::string status = res.value("status", "");
  const Json msg = res.value("message", Json());
  if (msg.is_string() && !msg.get<std::string>().empty())
    status += " (" + msg.get<std::string>() + ")";
  return status;
}

// One run: status, versions, figures, metrics, the resolved spec folded.
void RunBlock(Context* cx, ReportPage* page, const ResultRecord& r) {
  const Json& res = r.result;
  const Json timing = RecordTiming(r);
  const std::string over = OverPeriodFlag(timing);
  // The flag in the folded line, so a run that missed its period shows.
  page->BeginDetails(r.id + " \xE2\x80\x94 " + res.value("status", "") +
                         " \xE2\x80\x94 " + RunHeadline(res) +
                         (over.empty() ? "" : " \xE2\x80\x94 " + over),
                     AnchorId("run", r.id));
  page->Paragraph("Experiment: " + res.value("experiment", "") +
                  ". Status: " + StatusText(res) + ".");
  if (res.contains("versions") && res["versions"].is_object()) {
    std::string v;
    for (auto it = res["versions"].begin(); it != res["versions"].end(); ++it) {
      v += (v.empty() ? "" : ", ") + it.key() + " " + CellText(it.value());
    }
    page->Paragraph("Versions: " + v + ".");
  }
  // Only the trace its result names (and VerifyResult hashed).
  if (cx->can_plot && res.contains("trace_csv")) {
    BeginFigures(page);
    for (const FigurePlan& plan :
         RunFigures(r.id, r.dir, res, TraceColumns(r.dir))) {
      cx->Figure(page, plan);
    }
    EndFigures(page);
  }
  RunMetricsTables(page, res);
  RunTimingTable(page, timing);
  if (res.contains("spec"))
    page->CollapsedJson("Resolved spec", res["spec"].dump(2) + "\n");
  page->EndDetails();
}

// One figure per comparison group (model and primary signal) of `runs`
// that kept a trace: the group's primary signal overlaid (scripts/plot
// compare), shown unfolded so the section opens on a figure.
void OverlayFigures(Context* cx, ReportPage* page,
                    const std::vector<const ResultRecord*>& runs) {
  if (!cx->can_plot) return;
  std::map<std::string, std::vector<const ResultRecord*>> groups;
  for (const ResultRecord* r : runs) {
    const std::string signal = PrimarySignal(r->result);
    const std::vector<std::string> columns = TraceColumns(r->dir);
    if (r->result.contains("trace_csv") && !signal.empty() &&
        std::find(columns.begin(), columns.end(), signal) != columns.end())
      groups[RunGroupKey(r->result)].push_back(r);
  }
  if (groups.empty()) return;
  BeginFigures(page);
  for (const auto& [key, members] : groups) {
    FigurePlan plan;
    plan.kind = "compare";
    for (const ResultRecord* r : members) plan.args.push_back(r->dir);
    const std::string signal = PrimarySignal(members.front()->result);
    plan.args.insert(plan.args.end(), {"--signal", signal});
    for (const ResultRecord* r : members)
      plan.args.insert(plan.args.end(), {"--label", r->id});
    // "spring.xml · force [N]" -> compare_spring_xml_force_N.png
    std::string stem;
    for (char c : key) {
      const bool word = std::isalnum(static_cast<unsigned char>(c));
      if (word) {
        stem += c;
      } else if (!stem.empty() && stem.back() != '_') {
        stem += '_';
      }
    }
    while (!stem.empty() && stem.back() == '_') stem.pop_back();
    plan.file = "compare_" + stem + ".png";
    plan.caption = signal + " of " + std::to_string(members.size()) +
                   (members.size() == 1 ? " run" : " runs overlaid") + " (" +
                   key + ")";
    cx->Figure(page, plan);
  }
  EndFigures(page);
}

// A study's runs: their overlay, then one folded block each (their
// comparison is at the top).
void RunsOfStudy(Context* cx, ReportPage* page,
                 const std::vector<const ResultRecord*>& runs) {
  if (runs.empty()) return;
  OverlayFigures(cx, page, runs);
  page->Paragraph("Runs (click to unfold; compared at the top):");
  for (const ResultRecord* r : runs) RunBlock(cx, page, *r);
}

// The text of the Markdown heading line starting at `at` ("## x" -> "x").
std::string HeadingText(const std::string& md, size_t at) {
  const size_t start = md.find(' ', at) + 1;
  return md.substr(start, md.find('\n', at) - start);
}

// A paper's tables, then its verdict summary in view (the "## ... verdicts"
// heading: counts per claim group); the rows not reproduced and the full
// verdict table each folded (ReportOptions::paper_tables).
void PaperSection(ReportPage* page, const std::string& md) {
  size_t at = md.find("\n## ");
  for (; at != std::string::npos; at = md.find("\n## ", at + 1)) {
    if (HeadingText(md, at + 1).find("verdicts") != std::string::npos) break;
  }
  const size_t failed =
      at == std::string::npos
          ? at
          : md.find(std::string("\n### ") + kVerdictsNotReproduced, at);
  const size_t full =
      failed == std::string::npos ? failed : md.find("\n## ", failed);
  if (full == std::string::npos) {
    page->Markdown(md, 2);
    return;
  }
  page->Markdown(md.substr(0, failed + 1), 2);
  page->BeginDetails(HeadingText(md, failed + 1) + " (click to unfold)");
  const size_t failed_body = md.find('\n', failed + 1) + 1;
  page->Markdown(md.substr(failed_body, full + 1 - failed_body), 2);
  page->EndDetails();
  // The full table ends with its count line: the summary repeats it.
  const std::string title = HeadingText(md, full + 1);
  page->BeginDetails(title + " (click to unfold)");
  page->Markdown(md.substr(md.find('\n', full + 1) + 1), 2);
  page->EndDetails();
}

struct SweepInfo {
  fs::path dir;
  std::string rel;
  // Where its summary pair is: DIR, or its store's temporary export.
  std::shared_ptr<const SummaryFolder> summary;
};

void SweepSection(Context* cx, ReportPage* page, const SweepInfo& s) {
  const fs::path summary = fs::path(s.summary->path()) / "summary.json";
  const Json doc = ReadJsonFile(summary.string());
  VerifySummaryPair(summary.string(), doc);
  const PivotHint hint = PivotHintOf(doc, summary.string());
  page->Heading(
      3,
      "Sweep: " + s.rel + (hint.title.empty() ? "" : " (" + hint.title + ")"),
      AnchorId("sweep", s.rel));
  SweepOverview(page, doc, hint, s.dir, cx->page_dir);
  // Timing from the variants' folders, never from summary.json.
  const std::map<std::string, Json> timings = cx->SweepTimings(doc, s.dir);
  const std::string timing_line = SweepTimingLine(timings);
  if (!timing_line.empty()) page->Paragraph(timing_line);
  // The figure in view; the pivots and variants folded: fifty sweeps stay
  // one screen each.
  if (cx->can_plot) {
    BeginFigures(page);
    for (const FigurePlan& plan :
         SweepFigures(doc, hint, s.summary->path(), s.rel)) {
      cx->Figure(page, plan);
    }
    std::string key = s.rel;
    std::replace(key.begin(), key.end(), '/', '_');
    cx->LooseFigures(page, key);
    EndFigures(page);
  }
  page->BeginDetails("Pivot tables and variants (click to unfold)");
  page->Markdown(
      PivotTable(summary.string(), hint.options, TableFormat::kMarkdown), 3);
  SweepVariantsTable(page, doc, hint, s.dir, cx->page_dir, timings);
  page->EndDetails();
}

void TuningSection(Context* cx, ReportPage* page) {
  std::vector<std::vector<std::string>> rows;
  std::vector<fs::path> tunings;
  for (const std::string& dir : cx->o.tune_dirs) {
    if (!fs::is_directory(dir))
      throw InputError("--tune", "", dir + ": folder not found");
    std::vector<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(dir)) {
      if (e.path().filename() == "best.json")
        files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end());
    if (files.empty())
      throw InputError("--tune", "", dir + ": no best.json in the folder");
    for (const std::string& f : files) {
      rows.push_back(TuningRow(
          ReadJsonFile(f),
          fs::path(f).parent_path().lexically_relative(dir).string()));
      tunings.push_back(fs::path(f).parent_path());
    }
  }
  page->Heading(2, "Tuning", "tuning");
  page->Markdown(
      MarkdownTable({"tuning", "objective", "start", "best", "best parameters"},
                    rows),
      2);
  if (!cx->can_plot) return;
  BeginFigures(page);
  for (const fs::path& t : tunings) {
    if (!fs::is_regular_file(t / "history.csv")) continue;
    FigurePlan plan;
    plan.kind = "history";
    plan.args = {t.string()};
    std::string name = t.lexically_normal().generic_string();
    std::replace(name.begin(), name.end(), '/', '_');
    plan.file = "tune" + name + ".png";
    plan.caption = "tuning history of " + t.filename().string();
    cx->Figure(page, plan);
  }
  EndFigures(page);
}

// A folder of `ortholab tune` outputs under the results folder: a tuning
// (best.json) or a trade-off front (pareto.json).
struct TuningInfo {
  fs::path dir;
  std::string rel;
};

// One figure in view, when figures are drawn.
void OneFigure(Context* cx, ReportPage* page, const FigurePlan& plan) {
  if (!cx->can_plot) return;
  BeginFigures(page);
  cx->Figure(page, plan);
  EndFigures(page);
}

// The robust tunes' table (aggregates over the draws, constraints met), each
// tuning's constraints and history, each front's figure and points.
void RobustSection(Context* cx, ReportPage* page,
                   const std::vector<TuningInfo>& tunings,
                   const std::vector<TuningInfo>& fronts, size_t runs) {
  page->Heading(2, "Robust design", "robust");
  page->Paragraph(std::to_string(tunings.size()) + " tuning(s) and " +
                  std::to_string(fronts.size()) +
                  " trade-off front(s) under the results folder; their " +
                  std::to_string(runs) +
                  " evaluation run(s) are not listed as runs. The "
                  "objective's mean, p95 and max are over the uncertainty "
                  "draws and scenarios at the best point; success is the "
                  "fraction of them that ended ok with every constraint met "
                  "(docs/robust.md).");
  if (cx->can_plot) {
    BeginFigures(page);
    cx->LooseFigures(page, "robust");
    EndFigures(page);
  }
  if (!tunings.empty()) {
    std::vector<std::vector<TableCell>> rows;
    for (const TuningInfo& t : tunings) {
      rows.push_back(
          RobustTuneRow(ReadJsonFile((t.dir / "best.json").string()), t.rel));
      rows.back().front().href = cx->Href(t.dir / "best.json");
    }
    page->Table(RobustTuneHeader(), rows, rows.size() > 6);
  }
  for (const TuningInfo& t : tunings) {
    page->Heading(3, "Robust tune: " + t.rel, AnchorId("robust", t.rel));
    const Json best = ReadJsonFile((t.dir / "best.json").string());
    ConstraintsTable(page, best);
    if (fs::is_regular_file(t.dir / "history.csv")) {
      OneFigure(cx, page,
                {"history",
                 {t.dir.string()},
                 "robust_" + FlatName(t.rel) + "_history.png",
                 "tuning history of " + t.rel});
    }
  }
  for (const TuningInfo& f : fronts) {
    const Json pareto = ReadJsonFile((f.dir / "pareto.json").string());
    page->Heading(3, "Trade-off front: " + f.rel, AnchorId("front", f.rel));
    std::string objectives;
    for (const Json& o : Member(pareto, "objectives"))
      objectives += (objectives.empty() ? "" : " against ") + CellText(o);
    page->Paragraph(objectives + ": " + ParetoSummary(pareto) + ".");
    OneFigure(cx, page,
              {"pareto",
               {f.dir.string()},
               "pareto_" + FlatName(f.rel) + ".png",
               "trade-off front " + f.rel});
    page->BeginDetails("Points of the front (click to unfold)");
    ParetoPointsTable(page, pareto);
    page->EndDetails();
  }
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
  CollectOptions collect;
  collect.verify_traces = o.plots;  // the figures read them
  std::vector<ResultRecord> records = CollectResults({o.results_dir}, collect);
  if (records.empty()) {
    throw InputError(o.results_dir, "", "no result.json found in the folder");
  }
  ORTHOLAB_CHECK(o.paper_dirs.empty() || (o.has_paper_tables && o.paper_tables),
                 "a report with papers needs their tables' functions");
  for (const std::string& dir : o.paper_dirs) {
    if (!o.has_paper_tables(dir)) {
      throw InputError("--paper", "",
                       dir + ": no paper_tables.json in the folder");
    }
  }

  std::string script = o.plot_script;
  if (script.empty()) {
    const std::string data = DataDir();
    if (!data.empty()) script = data + "/scripts/plot";
  }
  const std::string python =
      o.python.empty() ? std::string("/usr/bin/python3") : o.python;
  const fs::path page_dir = fs::path(o.out).parent_path();
  Context cx{o,     page_dir,
             false, FigureDrawer(script, (page_dir / "figures").string()),
             {},    {},
             {},    {}};
  for (const ResultRecord& r : records)
    cx.by_dir[fs::path(r.dir).lexically_normal().string()] = &r;
  cx.can_plot = o.plots && ::access(python.c_str(), X_OK) == 0 &&
                ::access(script.c_str(), X_OK) == 0;
  if (cx.can_plot) {
    for (const auto& e : fs::directory_iterator(o.results_dir)) {
      if (e.is_regular_file() && e.path().extension() == ".png")
        cx.loose_figures.push_back(e.path());
    }
    std::sort(cx.loose_figures.begin(), cx.loose_figures.end());
  }

  // Sweeps (a sweep.json with its summary pair or store), and the runs
  // outside them.
  std::vector<SweepInfo> sweeps;
  std::vector<TuningInfo> tunings, fronts, fit_dirs;
  for (auto it = fs::recursive_directory_iterator(o.results_dir);
       it != fs::recursive_directory_iterator(); ++it) {
    // A killed merge's hidden staging folder is no sweep (as CollectResults).
    if (it->path().filename().string().rfind('.', 0) == 0) {
      it.disable_recursion_pending();
      continue;
    }
    // A sweep: its summary pair beside its plan, or its store (the
    // summaries not written: read from the store's export).
    if (it->path().filename() == "sweep.json" && it->is_regular_file()) {
      const fs::path dir = it->path().parent_path();
      auto summary =
          std::make_shared<const SummaryFolder>(dir.string(), o.write_summary);
      if (summary->has_summary())
        sweeps.push_back({dir,
                          fs::relative(dir, o.results_dir).generic_string(),
                          std::move(summary)});
    }
    const std::string file = it->path().filename().string();
    // A fit (`ortholab fit`): fit.json beside its history.json.
    if (file == "fit.json" && it->is_regular_file() &&
        fs::is_regular_file(it->path().parent_path() / "history.json")) {
      const fs::path dir = it->path().parent_path();
      fit_dirs.push_back(
          {dir, fs::relative(dir, o.results_dir).generic_string()});
    }
    if ((file == "best.json" || file == "pareto.json") &&
        it->is_regular_file()) {
      const fs::path dir = it->path().parent_path();
      (file == "best.json" ? tunings : fronts)
          .push_back({dir, fs::relative(dir, o.results_dir).generic_string()});
    }
  }
  // A best.json inside a front's folder is one of its points; a tuning
  // inside a --tune folder has the "Tuning" section.
  auto in_front_or_tune_dir = [&](const TuningInfo& t) {
    for (const TuningInfo& f : fronts)
      if (AtOrUnder(t.dir.string(), f.dir.string())) return true;
    for (const std::string& d : o.tune_dirs)
      if (AtOrUnder(t.dir.string(), d)) return true;
    return false;
  };
  std::vector<TuningInfo> all_tunings = tunings;
  all_tunings.insert(all_tunings.end(), fronts.begin(), fronts.end());
  // A fit's evaluations (DIR/runs/<id>) are its own, as a tune's.
  all_tunings.insert(all_tunings.end(), fit_dirs.begin(), fit_dirs.end());
  tunings.erase(
      std::remove_if(tunings.begin(), tunings.end(), in_front_or_tune_dir),
      tunings.end());
  fronts.erase(std::remove_if(fronts.begin(), fronts.end(),
                              [&](const TuningInfo& f) {
                                for (const std::string& d : o.tune_dirs)
                                  if (AtOrUnder(f.dir.string(), d)) return true;
                                return false;
                              }),
               fronts.end());
  auto by_rel = [](const TuningInfo& a, const TuningInfo& b) {
    return a.rel < b.rel;
  };
  std::sort(tunings.begin(), tunings.end(), by_rel);
  std::sort(fronts.begin(), fronts.end(), by_rel);
  std::sort(
      sweeps.begin(), sweeps.end(),
      [](const SweepInfo& a, const SweepInfo& b) { return a.rel < b.rel; });
  std::vector<const ResultRecord*> runs;
  size_t variants = 0, tuning_runs = 0;
  for (const ResultRecord& r : records) {
    bool in_sweep = false, in_tuning = false;
    for (const SweepInfo& s : sweeps) in_sweep |= Under(r.dir, s.dir.string());
    // The evaluations of a tune (DIR/runs/<id>) belong to it.
    for (const TuningInfo& t : all_tunings)
      in_tuning |= Under(r.dir, t.dir.string());
    if (in_sweep) {
      ++variants;
    } else if (in_tuning) {
      ++tuning_runs;
    } else {
      runs.push_back(&r);
    }
  }

  ReportPage page(o.format);
  page.Heading(2, "Comparison of like with like", "comparison");
  page.Paragraph(
      "Every run outside a sweep, one table per primary signal and unit. "
      "Bold: the best value of a column within its table (\xE2\x86\x93 "
      "lowest, |\xE2\x86\x93| closest to 0), among the runs that ended ok; "
      "columns without an arrow have no better direction.");
  ComparisonTables(&page, runs, 3);

  // Papers: their tables, figures and runs.
  std::set<const ResultRecord*> placed;
  for (const std::string& dir : o.paper_dirs) {
    const std::string name = PaperName(dir);
    const fs::path sub = fs::path(o.results_dir) / name;
    const std::string results =
        fs::is_directory(sub) ? sub.string() : o.results_dir;
    page.Heading(2, "Paper: " + name, AnchorId("paper", name));
    PaperSection(&page, o.paper_tables(dir, results));
    BeginFigures(&page);
    cx.LooseFigures(&page, name);
    EndFigures(&page);
    std::vector<const ResultRecord*> mine;
    for (const ResultRecord* r : runs) {
      if (!placed.count(r) && r->id.rfind(name + "/", 0) == 0) {
        mine.push_back(r);
        placed.insert(r);
      }
    }
    RunsOfStudy(&cx, &page, mine);
  }

  // The other runs, by model and primary signal.
  std::map<std::string, std::vector<const ResultRecord*>> groups;
  for (const ResultRecord* r : runs) {
    if (!placed.count(r)) groups[RunGroupKey(r->result)].push_back(r);
  }
  for (const auto& [key, members] : groups) {
    page.Heading(2, "Runs: " + key, AnchorId("runs", key));
    RunsOfStudy(&cx, &page, members);
  }

  if (!sweeps.empty()) {
    page.Heading(2, "Sweeps", "sweeps");
    page.Paragraph(std::to_string(sweeps.size()) + " sweep(s), " +
                   std::to_string(variants) + " variant result(s).");
  }
  for (const SweepInfo& s : sweeps) SweepSection(&cx, &page, s);

  if (!tunings.empty() || !fronts.empty())
    RobustSection(&cx, &page, tunings, fronts, tuning_runs);
  if (!o.tune_dirs.empty()) TuningSection(&cx, &page);
  std::sort(fit_dirs.begin(), fit_dirs.end(), by_rel);
  std::vector<FitReport> fits;
  for (const TuningInfo& f : fit_dirs)
    fits.push_back({f.rel, ReadJsonFile((f.dir / "fit.json").string())});
  IdentifySection(&page, fits);

  if (cx.shown.size() < cx.loose_figures.size()) {
    page.Heading(2, "Other figures", "figures");
    BeginFigures(&page);
    cx.LooseFigures(&page, "");
    EndFigures(&page);
  }

  std::string note = "Generated by ortholab " + std::string(ORTHOLAB_VERSION) +
                     " from " + std::to_string(records.size()) +
                     " result(s) under " + o.results_dir +
                     ". The page holds no timestamps: the same results give "
                     "the same page.";
  if (!o.plots) {
    note += " Figures were not drawn (--no-plots).";
  } else if (!cx.can_plot) {
    note +=
        " Figures were left out: " + python + " or " + script + " is missing.";
  }
  return page.Assemble("ortholab report: " + o.results_dir, note);
}

void WriteReport(const ReportOptions& o) {
  WriteFileAtomic(o.out, BuildReportPage(o));
}

}  // namespace ortholab
