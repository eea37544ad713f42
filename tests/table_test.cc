#include "report/table.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/text.h"
#include "sealed_result.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::Lines;
using testing::MarkdownCells;

namespace fs = std::filesystem;

Json Metrics(Json overshoot, Json steady, Json settling, Json ah, Json rms,
             Json max, Json windows = Json::object()) {
  return {{"overshoot_pct", overshoot},
          {"steady_error", steady},
          {"settling_time_s", settling},
          {"ah", ah},
          {"rms_error", rms},
          {"max_error", max},
          {"windows", windows}};
}

// Result folders in a scratch directory, read back with CollectResults.
class TableTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    root_ =
        fs::temp_directory_path() /
        ("ortholab_table_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  void Write(const std::string& id, const std::string& status,
             const Json& metrics, const std::string& message = "") {
    fs::create_directories(root_ / id);
    Json result = {{"schema_version", 1}, {"experiment", id},
                   {"status", status},    {"message", message},
                   {"metrics", metrics},  {"steps", 10001},
                   {"sim_time_s", 10.0}};
    testing::WriteSealedResult((root_ / id).string(), result);
  }

  // alpha and beta are ok, gamma diverged with the smallest numbers.
  void WriteThree() {
    Write("alpha", "ok",
          Metrics(12.3456, 0.5, 0.25, 3.9, 1.0, 2.0,
                  {{"after_step", {{"ah", 1.5}}}}));
    Write("beta", "ok",
          Metrics(5.0, 0.75, nullptr, nullptr, 0.5, 3.0,
                  {{"after_step", {{"ah", 0.9}}}}));
    Write("gamma", "diverged", Metrics(1.0, 0.1, 0.1, 0.01, 0.1, 0.1));
  }

  std::string Table(const std::vector<std::string>& keys, TableFormat f) {
    return ResultsTable(CollectResults({root_.string()}), keys, f);
  }

  fs::path root_;
};

TEST_F(TableTest, MarkdownExact) {
  Write("alpha", "ok", Metrics(12.3456, 0.5, 0.25, 3.9, 1.0, 2.0));
  Write("beta", "ok", Metrics(5.0, 0.75, nullptr, nullptr, 0.5, 3.0));
  EXPECT_EQ(Table({"overshoot_pct", "ah"}, TableFormat::kMarkdown),
            "| id    | status | overshoot_pct | ah      |\n"
            "| ----- | ------ | ------------- | ------- |\n"
            "| alpha | ok     | 12.35         | **3.9** |\n"
            "| beta  | ok     | **5**         | -       |\n");
}

TEST_F(TableTest, TimingColumnsComeFromTheTimingJsonOfEachResult) {
  Write("alpha", "ok", Metrics(12.3456, 0.5, 0.25, 3.9, 1.0, 2.0));
  Write("beta", "ok", Metrics(5.0, 0.75, nullptr, 2.5, 0.5, 3.0));
  Write("gamma", "ok", Metrics(5.0, 0.75, nullptr, 2.0, 0.5, 3.0));
  auto timing = [&](const std::string& id, const Json& belongs_to) {
    Json t = {{"wall_time_s", 0.5},
              {"realtime_factor", 20.5},
              {"controller_compute",
               {{"calls", 4000},
                {"period_us", 1000.0},
                {"p50_us", 3.25},
                {"p99_us", 7.5},
                {"max_us", 1250.25},
                {"over_period", 2}}},
              {"result_content_fnv1a64", belongs_to}};
    std::ofstream(root_ / id / "timing.json") << t.dump();
  };
  auto content = [&](const std::string& id) {
    return Json::parse(testing::ReadAll(
        (root_ / id / "result.json").string()))["content_fnv1a64"];
  };
  timing("alpha", content("alpha"));
  timing("beta", "0123456789abcdef");  // another run's: not shown
  // gamma has none.
  const auto records = CollectResults({root_.string()});
  EXPECT_EQ(ResultsTable(records, {"ah"}, TableFormat::kMarkdown, true),
            "| id    | status | ah    | compute_p50_us | compute_p99_us | "
            "compute_max_us | period_us | over_period | realtime_factor |\n"
            "| ----- | ------ | ----- | -------------- | -------------- | "
            "-------------- | --------- | ----------- | --------------- |\n"
            "| alpha | ok     | 3.9   | 3.25           | 7.5            | "
            "1250.25        | 1000      | 2           | 20.5            |\n"
            "| beta  | ok     | 2.5   | -              | -              | "
            "-              | -         | -           | -               |\n"
            "| gamma | ok     | **2** | -              | -              | "
            "-              | -         | -           | -               |\n");
  EXPECT_EQ(ResultsTable(records, {"ah"}, TableFormat::kCsv, true),
            "id,status,ah,compute_p50_us,compute_p99_us,compute_max_us,"
            "period_us,over_period,realtime_factor\n"
            "alpha,ok,3.9,3.25,7.5,1250.25,1000,2,20.5\n"
            "beta,ok,2.5,,,,,,\n"
            "gamma,ok,2,,,,,,\n");
  const std::string tex =
      ResultsTable(records, {"ah"}, TableFormat::kLatex, true);
  EXPECT_EQ(tex.rfind("\\begin{tabular}{ll" + std::string(7, 'r') + "}", 0), 0u)
      << tex;
  // Without --timing the table is as before.
  EXPECT_EQ(ResultsTable(records, {"ah"}, TableFormat::kCsv),
            "id,status,ah\nalpha,ok,3.9\nbeta,ok,2.5\ngamma,ok,2\n");
}

// Names and values reach Markdown as text: '<' and '&' are escaped, so no
// tag or entity is read from a run's name or a string metric.
TEST_F(TableTest, MarkdownEscapesHtmlInNamesAndValues) {
  Json m = Metrics(1.0, 0.5, 0.25, 3.9, 1.0, 2.0);
  m["note"] = "<script>alert(1)</script> & co";
  Write("a<img src=x>", "ok", m);
  const std::string md = Table({"note", "ah"}, TableFormat::kMarkdown);
  for (size_t i = md.find('<'); i != std::string::npos; i = md.find('<', i + 1))
    EXPECT_TRUE(i > 0 && md[i - 1] == '\\')
        << "a bare '<' at " << i << ": " << md;
  EXPECT_NE(md.find("\\<script>"), std::string::npos) << md;
  EXPECT_NE(md.find("\\&"), std::string::npos) << md;
  EXPECT_NE(md.find("a\\<img src=x>"), std::string::npos) << md;
}

// A best compares runs of one primary signal: a joint angle in rad is not
// "better" than a force in N.
TEST_F(TableTest, BestOnlyAmongRowsOfTheSamePrimarySignal) {
  Json q = Metrics(nullptr, nullptr, nullptr, nullptr, 0.01, 0.02);
  q["signal"] = "q2";
  Json f = Metrics(nullptr, nullptr, nullptr, nullptr, 2.0, 5.0);
  f["signal"] = "hand_force";
  Json g = f;
  g["rms_error"] = 3.0;
  Write("arm", "ok", q);
  Write("drag_a", "ok", f);
  Write("drag_b", "ok", g);
  const auto lines = Lines(Table({"rms_error"}, TableFormat::kMarkdown));
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(MarkdownCells(lines[2]),
            (std::vector<std::string>{"arm", "ok", "**0.01**"}));
  EXPECT_EQ(MarkdownCells(lines[3]),
            (std::vector<std::string>{"drag_a", "ok", "**2**"}));
  EXPECT_EQ(MarkdownCells(lines[4]),
            (std::vector<std::string>{"drag_b", "ok", "3"}));
}

TEST_F(TableTest, DefaultColumnsAndBestAmongOkRowsOnly) {
  WriteThree();
  const auto lines = Lines(Table({}, TableFormat::kMarkdown));
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(MarkdownCells(lines[0]),
            (std::vector<std::string>{"id", "status", "overshoot_pct",
                                      "steady_error", "settling_time_s", "ah",
                                      "rms_error", "max_error"}));
  EXPECT_EQ(MarkdownCells(lines[2]),
            (std::vector<std::string>{"alpha", "ok", "12.35", "**0.5**",
                                      "**0.25**", "**3.9**", "1", "**2**"}));
  EXPECT_EQ(MarkdownCells(lines[3]),
            (std::vector<std::string>{"beta", "ok", "**5**", "0.75", "-", "-",
                                      "**0.5**", "3"}));
  // gamma's numbers are the smallest, but it diverged: never bold.
  EXPECT_EQ(MarkdownCells(lines[4]),
            (std::vector<std::string>{"gamma", "diverged", "1", "0.1", "0.1",
                                      "0.01", "0.1", "0.1"}));
}

TEST_F(TableTest, TiesAreAllMarkedAndAllNullColumnHasNoMark) {
  Write("a", "ok", Metrics(2.0, 1.0, nullptr, nullptr, 1.0, 1.0));
  Write("b", "ok", Metrics(2.0, 3.0, nullptr, nullptr, 1.0, 1.0));
  Write("c", "ok", Metrics(4.0, 1.0, nullptr, nullptr, 1.0, 1.0));
  const auto lines = Lines(
      Table({"overshoot_pct", "steady_error", "ah"}, TableFormat::kMarkdown));
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(MarkdownCells(lines[2]),
            (std::vector<std::string>{"a", "ok", "**2**", "**1**", "-"}));
  EXPECT_EQ(MarkdownCells(lines[3]),
            (std::vector<std::string>{"b", "ok", "**2**", "3", "-"}));
  EXPECT_EQ(MarkdownCells(lines[4]),
            (std::vector<std::string>{"c", "ok", "4", "**1**", "-"}));
}

TEST_F(TableTest, DottedAndTopLevelKeys) {
  WriteThree();
  const auto lines = Lines(Table(
      {"windows.after_step.ah", "status", "steps", "sim_time_s", "nonexistent"},
      TableFormat::kMarkdown));
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(MarkdownCells(lines[0])[2], "windows.after_step.ah");
  // Integers print exactly, not as 1e+04.
  EXPECT_EQ(MarkdownCells(lines[2]),
            (std::vector<std::string>{"alpha", "ok", "1.5", "ok", "**10001**",
                                      "**10**", "-"}));
  EXPECT_EQ(MarkdownCells(lines[3]),
            (std::vector<std::string>{"beta", "ok", "**0.9**", "ok",
                                      "**10001**", "**10**", "-"}));
  // gamma has no after_step window.
  EXPECT_EQ(MarkdownCells(lines[4]),
            (std::vector<std::string>{"gamma", "diverged", "-", "diverged",
                                      "10001", "10", "-"}));
}

TEST_F(TableTest, FourSignificantDigits) {
  Write("a", "ok",
        Metrics(123456.0, 0.000123456, 1.0 / 3.0, 2.5e-7, 1e6, -0.5));
  const auto lines = Lines(Table({}, TableFormat::kMarkdown));
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(MarkdownCells(lines[2]),
            (std::vector<std::string>{"a", "ok", "**1.235e+05**",
                                      "**0.0001235**", "**0.3333**",
                                      "**2.5e-07**", "**1e+06**", "**-0.5**"}));
  EXPECT_EQ(FormatNumber(20.2, kTableDigits), "20.2");
  EXPECT_EQ(FormatNumber(19.999999999999996, kTableDigits), "20");
}

TEST_F(TableTest, CsvLeavesNullEmptyAndDoesNotMark) {
  WriteThree();
  EXPECT_EQ(Table({"overshoot_pct", "ah", "windows.after_step.ah"},
                  TableFormat::kCsv),
            "id,status,overshoot_pct,ah,windows.after_step.ah\n"
            "alpha,ok,12.35,3.9,1.5\n"
            "beta,ok,5,,0.9\n"
            "gamma,diverged,1,0.01,\n");
}

TEST_F(TableTest, CsvQuotesCommasAndQuotes) {
  Write("odd,name", "error", Metrics(1.0, 1.0, 1.0, 1.0, 1.0, 1.0),
        "said \"no\", twice");
  EXPECT_EQ(Table({"message"}, TableFormat::kCsv),
            "id,status,message\n"
            "\"odd,name\",error,\"said \"\"no\"\", twice\"\n");
}

TEST_F(TableTest, LatexEscapesAndMarks) {
  Write("run_50%_a&b#1", "ok", Metrics(5.0, 0.5, 1.0, nullptr, 1.0, 1.0));
  Write("z_other", "ok", Metrics(7.0, 0.25, 1.0, 2.0, 1.0, 1.0));
  EXPECT_EQ(Table({"overshoot_pct", "steady_error", "ah"}, TableFormat::kLatex),
            "\\begin{tabular}{llrrr}\n"
            "\\hline\n"
            "id & status & overshoot\\_pct & steady\\_error & ah \\\\\n"
            "\\hline\n"
            "run\\_50\\%\\_a\\&b\\#1 & ok & \\textbf{5} & 0.5 & - \\\\\n"
            "z\\_other & ok & 7 & \\textbf{0.25} & \\textbf{2} \\\\\n"
            "\\hline\n"
            "\\end{tabular}\n");
}

TEST_F(TableTest, MarkdownEscapesPipes) {
  Write("a|b", "error", Metrics(1.0, 1.0, 1.0, 1.0, 1.0, 1.0),
        "x | y\nsecond line");
  const std::string table = Table({"message"}, TableFormat::kMarkdown);
  const auto lines = Lines(table);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(
      MarkdownCells(lines[2]),
      (std::vector<std::string>{"a\\|b", "error", "x \\| y second line"}));
}

TEST_F(TableTest, NoResultsGivesHeaderOnly) {
  EXPECT_EQ(Table({"ah"}, TableFormat::kCsv), "id,status,ah\n");
  EXPECT_EQ(Lines(Table({"ah"}, TableFormat::kMarkdown)).size(), 2u);
}

TEST_F(TableTest, MalformedKeyIsAnInputError) {
  WriteThree();
  try {
    Table({"ah", "windows..ah"}, TableFormat::kCsv);
    FAIL() << "accepted windows..ah";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--metrics");
    EXPECT_NE(std::string(e.what()).find("windows..ah"), std::string::npos);
  }
}

TEST(TableFormatTest, ParsesNamesAndRejectsOthers) {
  EXPECT_EQ(ParseTableFormat("markdown"), TableFormat::kMarkdown);
  EXPECT_EQ(ParseTableFormat("md"), TableFormat::kMarkdown);
  EXPECT_EQ(ParseTableFormat("csv"), TableFormat::kCsv);
  EXPECT_EQ(ParseTableFormat("latex"), TableFormat::kLatex);
  EXPECT_EQ(ParseTableFormat("tex"), TableFormat::kLatex);
  for (const std::string bad : {"", "html", "CSV", "markdown "}) {
    try {
      ParseTableFormat(bad);
      ADD_FAILURE() << "accepted \"" << bad << "\"";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("markdown, csv or latex"),
                std::string::npos);
    }
  }
}

TEST(SignalUnitTest, EveryChannelKindOfATraceHasAUnit) {
  EXPECT_EQ(SignalUnit("qpos.j2"), "rad or m");
  EXPECT_EQ(SignalUnit("qvel.slider"), "rad/s or m/s");
  EXPECT_EQ(SignalUnit("q2"), "rad");
  EXPECT_EQ(SignalUnit("qd7"), "rad/s");
  EXPECT_EQ(SignalUnit("u.motor3"), "ctrl");
  EXPECT_EQ(SignalUnit("wrist_torque_z"), "N m");
  EXPECT_EQ(SignalUnit("jt4_z"), "N m");
  EXPECT_EQ(SignalUnit("mpc.tau_j1"), "N m");
  EXPECT_EQ(SignalUnit("wrist_force_x"), "N");
  EXPECT_EQ(SignalUnit("intention_pos_y"), "m");
  EXPECT_EQ(SignalUnit("ee_pos_x"), "m");
  EXPECT_EQ(SignalUnit("mpc.qp_iterations"), "");
}

}  // namespace
}  // namespace ortholab
