#include "report/report_page.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "controllers/impedance.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "experiment/runner.h"
#include "experiment/spec.h"
#include "papers/paper_table.h"
#include "report/report_figures.h"
#include "report/result.h"
#include "report/results_store.h"
#include "sealed_result.h"
#include "sleepy_controller.h"
#include "store_edit_util.h"
#include "sweep/sweep_runner.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::ReadAll;
using testing::TempDir;

// Two short runs of the registry's spring model, with traces, in
// DIR/results/{soft,stiff}.
class ReportPageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("spring.xml", kSpringExampleMjcf);
    results_ = dir_.File("results");
    for (const auto& [name, kd] : std::vector<std::pair<std::string, double>>{
             {"soft", 400}, {"stiff", 1600}}) {
      Json doc = testing::SpringSpec();
      doc["duration"] = 0.5;
      doc["name"] = name;
      doc["controller"]["kd"] = kd;
      ExperimentSpec spec = ParseExperiment(doc, dir_.File(name + ".json"));
      ModelPtr model = LoadExperimentModel(spec);
      RunOutput out = RunExperiment(spec, model.get());
      WriteRunFiles(results_, spec, out, /*write_trace=*/true);
    }
  }

  ReportOptions Options(const std::string& out, ReportFormat format) {
    ReportOptions o;
    o.results_dir = results_;
    o.out = dir_.File(out);
    o.format = format;
    return o;
  }

  // A 2 x 2 sweep with its own pivot (md = -1: two error variants) into
  // results/NAME, with its summaries.
  SweepOptions RunPivotSweep(const std::string& name, bool layout_folders) {
    dir_.Write("base.json", R"({
      "name": "spring_sweep", "model": "spring.xml", "duration": 0.3,
      "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
      "reference": {"type": "step", "final": 40},
      "metrics": {"signal": "force", "reference": "ref"}})");
    const std::string file = dir_.Write("s.json", R"({"base": "base.json",
      "sweep": {"grid": {"controller.kd": [200, 800], "controller.md": [1, -1]}},
      "pivot": {"rows": "controller.kd", "metrics": ["steady_error"],
                "title": "stiffness"}})");
    SweepOptions so;
    so.out_dir = results_ + "/" + name;
    so.jobs = 1;
    so.progress = false;
    so.layout_folders = layout_folders;
    RunSweep(LoadSweepPlan(file, {}, {}, {}), so);
    WriteSweepSummary(so.out_dir);
    return so;
  }

  TempDir dir_;
  std::string results_;
};

void ExpectPage(const std::string& page_path, size_t expected_figures) {
  const std::string page = ReadAll(page_path);
  const fs::path page_dir = fs::path(page_path).parent_path();
  for (const char* name : {"soft", "stiff"}) {
    EXPECT_NE(page.find(std::string("Experiment: ") + name), std::string::npos)
        << name;
  }
  EXPECT_NE(page.find("Status: ok"), std::string::npos);
  EXPECT_EQ(page.find("could not be drawn"), std::string::npos) << page;
  std::regex re(R"re((?:href|src)="([^"]*)"|\]\(([^)]*)\))re");
  std::set<std::string> figures;
  for (auto it = std::sregex_iterator(page.begin(), page.end(), re);
       it != std::sregex_iterator(); ++it) {
    std::string link = (*it)[1].matched ? (*it)[1].str() : (*it)[2].str();
    ASSERT_FALSE(link.empty());
    EXPECT_EQ(link.find("://"), std::string::npos) << link;
    if (link[0] == '#') {  // an anchor of the page itself
      EXPECT_NE(page.find("id=\"" + link.substr(1) + "\""), std::string::npos)
          << link;
      continue;
    }
    const fs::path target = page_dir / link;
    ASSERT_TRUE(fs::is_regular_file(target)) << link;
    if (target.extension() == ".png" && figures.insert(link).second) {
      std::string png = ReadAll(target.string());
      ASSERT_GT(png.size(), 8u);
      EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    }
  }
  EXPECT_EQ(figures.size(), expected_figures);
}

TEST_F(ReportPageTest, HtmlPageWithFiguresIsCompleteAndStable) {
  ReportOptions o = Options("page/report.html", ReportFormat::kHtml);
  fs::create_directories(dir_.File("page"));
  WriteReport(o);
  // Each run's figure and the overlay of the two (one comparison group).
  ExpectPage(o.out, 3);
  const std::string page = ReadAll(o.out);
  EXPECT_NE(page.find("<div class=\"tablebox\"><table class=\"sortable\">"),
            std::string::npos);
  // Every table scrolls inside its box.
  const std::string box = "<div class=\"tablebox\">";
  size_t tables = 0, boxed = 0;
  for (size_t at = page.find("<table"); at != std::string::npos;
       at = page.find("<table", at + 1)) {
    ++tables;
    boxed +=
        at >= box.size() && page.compare(at - box.size(), box.size(), box) == 0;
  }
  EXPECT_GT(tables, 0u);
  EXPECT_EQ(boxed, tables);
  // The overlay is drawn and in view: before the first folded run.
  const size_t overlay = page.find("figures/compare_");
  ASSERT_NE(overlay, std::string::npos);
  EXPECT_LT(overlay, page.find("<details class=\"run\""));
  EXPECT_TRUE(fs::is_regular_file(
      dir_.File("page/figures/compare_spring_xml_force_N.png")))
      << page.substr(overlay, 80);
  EXPECT_NE(page.find("<details><summary>Resolved spec"), std::string::npos);
  EXPECT_NE(page.find("<nav id=\"toc\">"), std::string::npos);
  // Inline script and style only: nothing to fetch.
  EXPECT_NE(page.find("<script>"), std::string::npos);
  EXPECT_EQ(page.find("<script src"), std::string::npos);
  EXPECT_EQ(page.find("<link"), std::string::npos);
  EXPECT_NE(page.find("<img src=\"figures/soft.png\""), std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(dir_.File("page/figures/stiff.png")));
  WriteReport(o);
  EXPECT_EQ(ReadAll(o.out), page);
}

TEST_F(ReportPageTest, MarkdownPageWithFiguresIsCompleteAndStable) {
  ReportOptions o = Options("report.md", ReportFormat::kMarkdown);
  WriteReport(o);
  ExpectPage(o.out, 3);
  const std::string page = ReadAll(o.out);
  EXPECT_NE(page.find("```json"), std::string::npos);
  EXPECT_NE(page.find("![force tracking of soft](figures/soft.png)"),
            std::string::npos);
  WriteReport(o);
  EXPECT_EQ(ReadAll(o.out), page);
}

TEST_F(ReportPageTest, EachRunShowsItsComputeTimeAndFlagsCallsOverPeriod) {
  // 10 calls of a 10 ms period; the fourth sleeps 20 ms.
  Json doc = testing::SpringSpec();
  doc["name"] = "sleepy";
  doc["duration"] = 0.1;
  doc["controller"]["period_s"] = 0.01;
  ExperimentSpec spec = ParseExperiment(doc, dir_.File("sleepy.json"));
  testing::UseSleepyController(&spec, {4}, 0.02);
  ModelPtr model = LoadExperimentModel(spec);
  WriteRunFiles(results_, spec, RunExperiment(spec, model.get()), false);
  ReportOptions o = Options("report.md", ReportFormat::kMarkdown);
  o.plots = false;
  const std::string page = BuildReportPage(o);
  const std::string flag =
      "\xE2\x9A\xA0 1 of 10 controller calls over the 10000 us period";
  // In the run's folded line and under its timing table.
  const size_t block = page.find("**sleepy \xE2\x80\x94 ok");
  ASSERT_NE(block, std::string::npos) << page;
  const std::string line = page.substr(block, page.find('\n', block) - block);
  EXPECT_NE(line.find(flag), std::string::npos) << line;
  const std::string rest = page.substr(block);
  const size_t table = rest.find("| calls | period_us | p50_us ");
  ASSERT_NE(table, std::string::npos) << rest;
  EXPECT_LT(table, rest.find("Resolved spec"));
  EXPECT_NE(rest.find("| 10    | 10000     |"), std::string::npos) << rest;
  EXPECT_NE(rest.find(flag + ": the controller did not keep its control "
                             "period on this machine."),
            std::string::npos)
      << rest;
  // Every run has its table; HTML marks the warning.
  size_t tables = 0;
  for (size_t at = page.find("Real-time feasibility (timing.json");
       at != std::string::npos;
       at = page.find("Real-time feasibility (timing.json", at + 1))
    ++tables;
  EXPECT_EQ(tables, 3u);
  o.format = ReportFormat::kHtml;
  EXPECT_NE(BuildReportPage(o).find("<p class=\"st-bad\">" + flag),
            std::string::npos);
}

// Runs whose ids map to one figure file ("a_b", "a/b") get one figure each;
// a name with '#', '?' and '%' is linked URL-encoded; Markdown shows an
// HTML-like name as text.
TEST_F(ReportPageTest, FigureFilesAreDistinctAndLinksEncoded) {
  auto run = [&](const std::string& out, const std::string& name) {
    Json doc = testing::SpringSpec();
    doc["duration"] = 0.2;
    doc["name"] = name;
    ExperimentSpec spec = ParseExperiment(doc, dir_.File("spring.json"));
    ModelPtr model = LoadExperimentModel(spec);
    WriteRunFiles(out, spec, RunExperiment(spec, model.get()), true);
  };
  fs::remove_all(results_);
  run(results_, "a_b");
  run(results_ + "/a", "b");
  run(results_, "r#1?%<i>");
  ReportOptions o = Options("page/report.md", ReportFormat::kMarkdown);
  fs::create_directories(dir_.File("page"));
  WriteReport(o);
  const std::string page = ReadAll(o.out);
  std::set<std::string> images;
  const std::regex re(R"re(!\[[^\]]*\]\(([^)]*)\))re");
  for (auto it = std::sregex_iterator(page.begin(), page.end(), re);
       it != std::sregex_iterator(); ++it)
    images.insert((*it)[1].str());
  EXPECT_EQ(images.size(), 3u) << page;
  for (const std::string& src : images) {
    EXPECT_EQ(src.find_first_of("#?<"), std::string::npos) << src;
    // The encoded path names the file drawn.
    std::string file;
    for (size_t i = 0; i < src.size(); ++i) {
      if (src[i] == '%' && i + 2 < src.size()) {
        file += static_cast<char>(std::stoi(src.substr(i + 1, 2), nullptr, 16));
        i += 2;
      } else {
        file += src[i];
      }
    }
    EXPECT_TRUE(fs::is_regular_file(dir_.File("page/" + file))) << src;
  }
  EXPECT_NE(page.find("figures/r%231%3F%25%3Ci%3E.png"), std::string::npos)
      << page;
  // As text (the resolved spec is a fenced code block, shown as it is).
  EXPECT_NE(page.find("Experiment: r#1?%\\<i>."), std::string::npos) << page;
  EXPECT_NE(page.find("**r#1?%\\<i> "), std::string::npos) << page;
}

TEST_F(ReportPageTest, NoPlotsGivesNoImages) {
  ReportOptions o = Options("report.html", ReportFormat::kHtml);
  o.plots = false;
  WriteReport(o);
  const std::string page = ReadAll(o.out);
  EXPECT_EQ(page.find("<img"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_.File("figures")));
  ExpectPage(o.out, 0);

  ReportOptions md = Options("report.md", ReportFormat::kMarkdown);
  md.plots = false;
  WriteReport(md);
  EXPECT_EQ(ReadAll(md.out).find("!["), std::string::npos);
}

TEST_F(ReportPageTest, TuningOutputsAreTabulated) {
  // A best.json as `ortholab tune` writes it (the fields the page reads).
  dir_.Write("tune/impedance_ah/best.json", R"({
      "objective": 9.74, "objective_spec": "ah", "aggregate": "mean",
      "params": {"controller.bd": 81.6, "controller.kd": 0},
      "scenarios": [{"name": "t1_impedance", "file": "t1.json"},
                    {"name": "t2_impedance", "file": "t2.json"}],
      "start": {"objective": 29.53, "params": {"controller.kd": 800}}})");
  ReportOptions o = Options("report.md", ReportFormat::kMarkdown);
  o.plots = false;
  o.tune_dirs = {dir_.File("tune")};
  std::string page = BuildReportPage(o);
  EXPECT_NE(page.find("## Tuning"), std::string::npos) << page;
  EXPECT_NE(page.find("| impedance_ah "), std::string::npos) << page;
  EXPECT_NE(page.find("ah (mean over t1_impedance, t2_impedance)"),
            std::string::npos)
      << page;
  EXPECT_NE(page.find("| 29.53 "), std::string::npos) << page;
  EXPECT_NE(page.find("| 9.74 "), std::string::npos) << page;
  EXPECT_NE(page.find("controller.bd = 81.6, controller.kd = 0"),
            std::string::npos)
      << page;
  o.tune_dirs = {dir_.File("nothing")};
  EXPECT_THROW(BuildReportPage(o), InputError);
}

TEST_F(ReportPageTest, RobustTunesAndFrontsHaveTheirSection) {
  // A results folder of its own (no traces: two figures to draw): a run, a
  // robust tune (best.json, its history, an evaluation run DIR/runs/<id>)
  // and a front with a point's own tune.
  const std::string results = dir_.File("robust_results");
  Json doc = testing::SpringSpec();
  doc["duration"] = 0.2;
  for (const std::string& name : {"outside", "evaluation"}) {
    doc["name"] = name;
    ExperimentSpec spec = ParseExperiment(doc, dir_.File(name + ".json"));
    ModelPtr model = LoadExperimentModel(spec);
    WriteRunFiles(name == "outside" ? results : results + "/t1_adaptive/runs",
                  spec, RunExperiment(spec, model.get()),
                  /*write_trace=*/false);
  }
  dir_.Write("robust_results/t1_adaptive/best.json", R"({
      "objective": 4.25, "objective_spec": "ah", "aggregate": "max",
      "params": {"controller.xi1": 120.5},
      "start": {"objective": 31.6},
      "aggregates": {"mean": 3.1, "max": 4.25, "p95": 4.2, "success": 1},
      "constraints": [{"expression": "windows.recovery.overshoot_pct <= 5",
                       "value": 4.5, "bound": 5, "met": true,
                       "margin": 0.5}]})");
  dir_.Write("robust_results/t1_adaptive/history.csv",
             "eval,controller.xi1,objective\n0,50,31.6\n1,120.5,4.25\n");
  dir_.Write("robust_results/front/pareto.json", R"({
      "objectives": ["rms_error_mean_rad", "rms_torque_increment_max_Nm"],
      "points": [
        {"params": {"controller.kd": 400}, "objectives": [0.001, 0.5],
         "epsilon": 0.5, "feasible": true, "dominated": false},
        {"params": {"controller.kd": 800}, "objectives": [0.002, 0.2],
         "epsilon": 0.2, "feasible": true, "dominated": false},
        {"params": {"controller.kd": 900}, "objectives": [0.003, 0.6],
         "epsilon": 0.6, "feasible": false, "dominated": false}]})");
  dir_.Write("robust_results/front/point_1/best.json",
             R"({"objective": 0.002, "params": {"controller.kd": 800}})");

  ReportOptions o = Options("page/report.html", ReportFormat::kHtml);
  o.results_dir = results;
  fs::create_directories(dir_.File("page"));
  const std::string html = BuildReportPage(o);
  for (const char* figure :
       {"figures/robust_t1_adaptive_history.png", "figures/pareto_front.png"}) {
    EXPECT_NE(html.find(std::string("src=\"") + figure + "\""),
              std::string::npos)
        << figure;
    const std::string png = ReadAll(dir_.File(std::string("page/") + figure));
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << figure;
  }
  EXPECT_EQ(html.find("could not be drawn"), std::string::npos) << html;
  EXPECT_NE(html.find("href=\"../robust_results/t1_adaptive/best.json\""),
            std::string::npos);

  ReportOptions md = Options("report.md", ReportFormat::kMarkdown);
  md.results_dir = results;
  md.plots = false;
  const std::string page = BuildReportPage(md);
  EXPECT_NE(page.find("## Robust design"), std::string::npos) << page;
  EXPECT_NE(page.find("1 tuning(s) and 1 trade-off front(s)"),
            std::string::npos)
      << page;
  EXPECT_NE(page.find("their 1 evaluation run(s) are not listed"),
            std::string::npos);
  // The tune's row: aggregates, success in %, constraints met.
  EXPECT_NE(page.find("| ah (max) "), std::string::npos) << page;
  EXPECT_NE(page.find("| 100 % "), std::string::npos) << page;
  EXPECT_NE(page.find("| 1 of 1 met "), std::string::npos) << page;
  EXPECT_NE(page.find("### Robust tune: t1_adaptive"), std::string::npos);
  EXPECT_NE(page.find("| windows.recovery.overshoot_pct \\<= 5 "),
            std::string::npos)
      << page;
  EXPECT_NE(page.find("### Trade-off front: front"), std::string::npos);
  EXPECT_NE(page.find("rms_error_mean_rad against rms_torque_increment_max_Nm"
                      ": 3 points: 2 on the front, 0 dominated, 1 "
                      "infeasible."),
            std::string::npos)
      << page;
  // The front's point is no tuning of its own; the evaluation is no run.
  EXPECT_EQ(page.find("front/point_1"), std::string::npos) << page;
  EXPECT_EQ(page.find("Experiment: evaluation"), std::string::npos) << page;
  EXPECT_NE(page.find("Experiment: outside"), std::string::npos);

  // A tuning inside a --tune folder is in the "Tuning" table instead.
  md.tune_dirs = {results + "/t1_adaptive"};
  const std::string tuned = BuildReportPage(md);
  EXPECT_NE(tuned.find("## Tuning"), std::string::npos);
  EXPECT_NE(tuned.find("0 tuning(s) and 1 trade-off front(s)"),
            std::string::npos)
      << tuned;
}

TEST_F(ReportPageTest, MissingPlotterIsSaidInThePage) {
  ReportOptions o = Options("report.html", ReportFormat::kHtml);
  o.plot_script = dir_.File("no_such_plot");
  WriteReport(o);
  const std::string page = ReadAll(o.out);
  EXPECT_EQ(page.find("<img"), std::string::npos);
  EXPECT_NE(page.find("Figures were left out"), std::string::npos);
}

TEST_F(ReportPageTest, SweepsHaveTheirPivotAndStatusCounts) {
  // Each variant with its folder (result.json, timing.json), linked.
  const SweepOptions so = RunPivotSweep("sweep_kd", true);
  ReportOptions o = Options("report.md", ReportFormat::kMarkdown);
  o.plots = false;
  WriteReport(o);
  const std::string page = ReadAll(dir_.File("report.md"));
  EXPECT_NE(page.find("Sweep: sweep_kd (stiffness)"), std::string::npos)
      << page;
  // A killed merge's staging folder (hidden, complete but not renamed) is
  // neither a sweep nor runs of the page.
  fs::copy(so.out_dir, results_ + "/.merged.merge.AbC123",
           fs::copy_options::recursive);
  WriteReport(o);
  EXPECT_EQ(ReadAll(dir_.File("report.md")), page);
  // md = -1 is refused by the impedance: those two variants are errors.
  EXPECT_NE(page.find("4 variants: 2 error, 2 ok."), std::string::npos) << page;
  EXPECT_NE(page.find("steady_error (mean over ok variants; rows "
                      "controller.kd; best = lowest)"),
            std::string::npos)
      << page;
  // The variants with their swept values as columns, the best one linked,
  // and no section per variant.
  EXPECT_NE(page.find("| variant  | controller.kd | controller.md | status |"),
            std::string::npos)
      << page;
  EXPECT_NE(page.find("Best variant (lowest steady_error = "),
            std::string::npos)
      << page;
  EXPECT_EQ(page.find("**sweep_kd/"), std::string::npos) << page;
  EXPECT_NE(page.find("](results/sweep_kd/"), std::string::npos) << page;
  // The ok variants' compute times, from their timing.json (summary.json
  // holds none).
  for (const char* text :
       {"Controller compute per call (each variant's timing.json): p99 at "
        "most ",
        " timed variants had calls over their control period",
        "| compute_p99_us | compute_max_us | over_period |"})
    EXPECT_NE(page.find(text), std::string::npos) << text << "\n" << page;
  EXPECT_EQ(ReadAll(so.out_dir + "/summary.json").find("p99"),
            std::string::npos);
}

// A sweep written without its summaries (`--summaries never`, or auto above
// 20 000 variants) is found by its store and shown from the store's export:
// the same page as with the summaries; a tampered row is refused.
TEST_F(ReportPageTest, AStoreOnlySweepIsShownAsWithItsSummaries) {
  const SweepOptions so = RunPivotSweep("sweep_store", false);
  ReportOptions o = Options("report.md", ReportFormat::kMarkdown);
  o.plots = false;
  o.write_summary = [](const std::string& dir, const std::string& dest) {
    WriteSweepSummary(dir, dest);
  };
  const std::string with_summaries = BuildReportPage(o);
  EXPECT_NE(with_summaries.find("Sweep: sweep_store (stiffness)"),
            std::string::npos)
      << with_summaries;
  EXPECT_NE(with_summaries.find("4 variants: 2 error, 2 ok."),
            std::string::npos)
      << with_summaries;
  // The variants have no folder: nothing to link to.
  EXPECT_EQ(with_summaries.find("](results/sweep_store/"), std::string::npos)
      << with_summaries;
  RemoveSummaries(so.out_dir);
  EXPECT_EQ(BuildReportPage(o), with_summaries);
  EXPECT_FALSE(fs::exists(so.out_dir + "/summary.json"));
  // A row's params edited in the store (its checksum not): refused, named.
  testing::ExecOnStore(so.out_dir,
                       "UPDATE runs SET params = '[9, 9]' WHERE idx = 1");
  const InputError e = testing::ErrorOf([&] { BuildReportPage(o); });
  EXPECT_NE(e.file().find(kStoreFileName + std::string(" (variant ")),
            std::string::npos)
      << e.what();
  EXPECT_EQ(e.path(), "timing, params, id or folder") << e.what();
}

// A run of another signal and unit gets its own comparison table: no "best"
// across units, and a group of one has none.
TEST_F(ReportPageTest, ComparisonsGroupLikeWithLike) {
  testing::WriteSealedResult(dir_.File("results/joint"), Json::parse(R"json({
    "experiment": "joint", "status": "ok",
    "spec": {"model": "arm.xml", "metrics": {"signal": "q2", "stats": [
      {"name": "max_error_j2_rad", "stat": "max_abs_error", "signal": "q2"}]}},
    "metrics": {"signal": "q2", "reference": "ref_0", "ah": null,
      "overshoot_pct": null, "settling_time_s": null, "settled": null,
      "step_metrics_na": "the reference crosses the baseline (0)",
      "rms_error": 0.0001, "max_error": 0.0002, "max_error_j2_rad": 0.0002}})json"));
  ReportOptions o = Options("report.md", ReportFormat::kMarkdown);
  o.plots = false;
  const std::string page = BuildReportPage(o);
  const size_t force = page.find("### force [N] (2 run(s))");
  const size_t q2 = page.find("### q2 [rad] (1 run(s))");
  ASSERT_NE(force, std::string::npos) << page;
  ASSERT_NE(q2, std::string::npos) << page;
  // The statistic is a column, with its direction; a step metric that does
  // not apply is "n/a", and a lone run is nobody's best.
  const std::string q2_rows = page.substr(q2, page.find("<a id", q2) - q2);
  EXPECT_NE(q2_rows.find("max_error_j2_rad \xE2\x86\x93"), std::string::npos)
      << q2_rows;
  EXPECT_EQ(q2_rows.find("**"), std::string::npos) << q2_rows;
  EXPECT_NE(page.find("| n/a "), std::string::npos) << page;
  // The two force runs: the lower error is bold in its own table.
  const std::string force_rows = page.substr(force, q2 - force);
  EXPECT_NE(force_rows.find("**"), std::string::npos) << force_rows;
  EXPECT_NE(page.find("## Runs: spring.xml \xC2\xB7 force [N]"),
            std::string::npos)
      << page;
}

// The figure that fits the run: hand force and path for an admittance drag,
// joints with the band for a joint tracker, force tracking otherwise.
TEST(ReportFiguresTest, EachRunGetsTheFigureThatFitsIt) {
  auto kinds = [](const std::vector<FigurePlan>& plans) {
    std::vector<std::string> k;
    for (const FigurePlan& p : plans) k.push_back(p.kind);
    return k;
  };
  const Json drag = Json::parse(R"({"spec": {
      "controller": {"type": "admittance", "inner": {"position_signals": ["q1"]}},
      "environment": {"hand": {"site": "ee", "path": []}},
      "metrics": {"signal": "hand_force", "reference": 0.0}}})");
  auto plans = RunFigures("paper_b/drag_pid", "d", drag,
                          {"t", "hand_force", "ee_pos_x", "ee_pos_y"});
  EXPECT_EQ(kinds(plans), (std::vector<std::string>{"interaction", "path"}));
  EXPECT_EQ(plans[0].file, "paper_b_drag_pid.png");
  EXPECT_EQ(plans[1].file, "paper_b_drag_pid_path.png");
  // No end-effector columns: no path.
  EXPECT_EQ(kinds(RunFigures("x", "d", drag, {"t", "hand_force"})),
            (std::vector<std::string>{"interaction"}));

  const Json joints = Json::parse(R"({"metrics": {"band_abs": 0.02},
      "spec": {"controller": {"type": "pid3", "position_signals": ["q2", "q5"]},
               "metrics": {"signal": "q2", "reference": "ref_0"}}})");
  plans = RunFigures("t", "d", joints, {"t", "q2", "q5", "ref_0", "ref_1"});
  ASSERT_EQ(kinds(plans), (std::vector<std::string>{"joints"}));
  EXPECT_EQ(plans[0].args, (std::vector<std::string>{"d", "--band", "0.02"}));

  const Json force = Json::parse(R"({"spec": {
      "controller": {"type": "impedance"},
      "metrics": {"signal": "traction_force", "reference": "ref"}}})");
  plans = RunFigures("t1", "d", force, {"t", "traction_force", "ref"});
  ASSERT_EQ(kinds(plans), (std::vector<std::string>{"force"}));
  EXPECT_EQ(plans[0].args,
            (std::vector<std::string>{"d", "--signal", "traction_force",
                                      "--reference", "ref"}));
  // A reference column the trace lacks: no figure rather than a broken one.
  EXPECT_TRUE(RunFigures("t1", "d", force, {"t", "traction_force"}).empty());
}

// A paper's verdicts: the counts per claim group in view, the rows not
// reproduced and the full table each folded under its own summary.
TEST_F(ReportPageTest, APapersVerdictSummaryIsShownAndItsFullTableFolded) {
  dir_.Write("paper_t/paper_tables.json", R"({"title": "Paper T",
    "tables": [{"title": "Table 1",
                "columns": [{"key": "ah", "label": "AH"}],
                "rows": [{"controller": "soft", "experiment": "soft"},
                         {"controller": "stiff", "experiment": "stiff"}]}]})");
  dir_.Write("paper_t/claims.json", R"({"title": "Paper T: verdicts",
    "claims": [
      {"id": "T1.ah", "claim": "AH", "paper": 0, "tolerance": {"abs": 1e9},
       "ours": [{"protocol": "sim", "experiment": "soft", "metric": "ah"}]},
      {"id": "T1.big", "claim": "AH is huge", "paper": 1e9,
       "tolerance": {"abs": 1},
       "why": {"text": "ours is small", "table": "T1", "window": "whole run",
               "direction": "below"},
       "ours": [{"protocol": "sim", "experiment": "stiff", "metric": "ah"}]}]})");
  ReportOptions o = Options("report.html", ReportFormat::kHtml);
  o.paper_dirs = {dir_.File("paper_t")};
  o.plots = false;
  SetPaperTables(&o);
  const std::string page = BuildReportPage(o);
  const std::string counts =
      "2 rows: 1 reproduced, 0 differ, 1 not reproduced, 0 calibrated";
  const size_t shown = page.find(counts);
  const size_t failed = page.find(
      "<details class=\"run\"><summary>Rows not reproduced (1) (click to "
      "unfold)</summary>");
  const size_t full = page.find(
      "<details class=\"run\"><summary>Paper T: verdicts: every row (click to "
      "unfold)</summary>");
  ASSERT_NE(shown, std::string::npos) << page;
  ASSERT_NE(failed, std::string::npos) << page;
  ASSERT_NE(full, std::string::npos) << page;
  EXPECT_LT(shown, failed);
  EXPECT_LT(failed, full);
  // The failed row in the first fold, every row (with its verdict column)
  // in the second.
  const size_t reason = page.find("ours is small", failed);
  EXPECT_LT(reason, full);
  EXPECT_NE(page.find("<th>verdict</th>", full), std::string::npos) << page;
  EXPECT_EQ(page.find("<th>verdict</th>"), page.find("<th>verdict</th>", full));
}

TEST_F(ReportPageTest, BadInputIsInputError) {
  ReportOptions o = Options("report.html", ReportFormat::kHtml);
  o.results_dir = dir_.File("missing");
  EXPECT_THROW(BuildReportPage(o), InputError);
  fs::create_directories(dir_.File("empty"));
  o.results_dir = dir_.File("empty");
  EXPECT_THROW(BuildReportPage(o), InputError);
  o = Options("report.html", ReportFormat::kHtml);
  o.paper_dirs = {dir_.File("empty")};
  SetPaperTables(&o);
  EXPECT_THROW(BuildReportPage(o), InputError);
  EXPECT_THROW(ParseReportFormat("pdf", "x.html"), InputError);
  EXPECT_EQ(ParseReportFormat("", "x.md"), ReportFormat::kMarkdown);
  EXPECT_EQ(ParseReportFormat("", "x.html"), ReportFormat::kHtml);
}

}  // namespace
}  // namespace ortholab
