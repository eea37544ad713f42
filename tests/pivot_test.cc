#include "report/pivot.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/json_reader.h"
#include "core/text.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::MarkdownCells;

using ::ortholab::testing::ErrorOf;
using ::ortholab::testing::TempDir;

const std::vector<std::string> kPaths = {"controller.kd", "controller.xi1"};
const std::vector<std::string> kMetrics = {"ah", "settling_time_s",
                                           "windows.after_change.ah"};

// A summary.json laid out as WriteSweepSummary writes it: the head line, then
// one variant per line.
std::string Summary(const std::vector<Json>& variants,
                    const std::vector<std::string>& paths = kPaths,
                    const std::vector<std::string>& metrics = kMetrics) {
  Json head = {{"schema_version", 1},
               {"experiment", "spring"},
               {"paths", paths},
               {"metrics", metrics},
               {"size", variants.size()}};
  std::string s = "{\"head\": " + head.dump() + ",\n\"variants\": [\n";
  for (size_t i = 0; i < variants.size(); ++i) {
    s += variants[i].dump() + (i + 1 < variants.size() ? ",\n" : "\n");
  }
  return s + "]}\n";
}

// Writes `summary` as DIR/summary.json with the (empty) summary.csv it
// names beside it, as WriteSweepSummary pairs them; returns the file.
std::string WriteSummary(const TempDir& dir, std::string summary) {
  dir.Write("summary.csv", "");
  summary = summary.substr(0, summary.rfind('}')) +
            ",\n\"summary_csv\": {\"bytes\": 0, \"fnv1a64\": \"" +
            Fnv1a64Hex("") + "\"},\n";
  return dir.Write("summary.json", summary + "\"content_fnv1a64\": \"" +
                                       Fnv1a64Hex(summary) + "\"}\n");
}

// One variant; metrics not given are null, as in a real summary.
Json Variant(int index, Json params, Json ah, Json settling = nullptr,
             const std::string& status = "ok") {
  return {{"index", index},
          {"id", "v" + std::to_string(index)},
          {"params", params},
          {"status", status},
          {"message", status == "ok" ? "" : "blew up"},
          {"metrics",
           {{"ah", ah},
            {"settling_time_s", settling},
            {"windows.after_change.ah", nullptr}}}};
}

Json KdXi(Json kd, Json xi) {
  return {{"controller.kd", kd}, {"controller.xi1", xi}};
}

PivotOptions Opts(const std::string& rows, const std::string& cols = "") {
  PivotOptions o;
  o.rows = rows;
  o.cols = cols;
  return o;
}

// The four corners of a 2 x 2 grid, one variant each.
std::vector<Json> Grid() {
  return {Variant(0, KdXi(10, 0.5), 3.0, 1.0),
          Variant(1, KdXi(10, 1.0), 4.0, 2.0),
          Variant(2, KdXi(20, 0.5), 2.5, nullptr),
          Variant(3, KdXi(20, 1.0), 5.0, 0.5)};
}

// The Markdown row whose first cell is `label`.
std::vector<std::string> RowOf(const std::string& text,
                               const std::string& label) {
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    std::string line = text.substr(pos, end - pos);
    auto cells = MarkdownCells(line);
    if (!cells.empty() && cells[0] == label) return cells;
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  return {};
}

TEST(PivotTest, TwoDMarkdownKnownValuesBoldsTheLowest) {
  TempDir dir;
  std::string file = WriteSummary(dir, Summary(Grid()));
  EXPECT_EQ(PivotTable(file, Opts("controller.kd", "controller.xi1"),
                       TableFormat::kMarkdown),
            "## ah (mean over ok variants; rows controller.kd, columns "
            "controller.xi1; best = lowest)\n"
            "\n"
            "| controller.kd \\ controller.xi1 | 0.5     | 1   |\n"
            "| ------------------------------ | ------- | --- |\n"
            "| 10                             | 3       | 4   |\n"
            "| 20                             | **2.5** | 5   |\n"
            "\n"
            "cells: mean of 1 variant each\n");
}

TEST(PivotTest, HigherIsBetterBoldsTheHighestAndTies) {
  TempDir dir;
  auto v = Grid();
  v[0] = Variant(0, KdXi(10, 0.5), 5.0, 1.0);  // ties with kd=20, xi1=1
  std::string file = WriteSummary(dir, Summary(v));
  PivotOptions o = Opts("controller.kd", "controller.xi1");
  o.lower_is_better = false;
  std::string t = PivotTable(file, o, TableFormat::kMarkdown);
  EXPECT_NE(t.find("best = highest"), std::string::npos) << t;
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "**5**", "4"}));
  EXPECT_EQ(RowOf(t, "20"), (std::vector<std::string>{"20", "2.5", "**5**"}));
}

// Two seeds per (kd, xi1) cell: 1 and 3 at (10, 0.5), 2 and 6 at (10, 1),
// 8 and 4 at (20, 0.5), 7 and 7 at (20, 1).
std::string Seeds(const TempDir& dir) {
  std::vector<Json> v;
  const double ah[4][2] = {{1, 3}, {2, 6}, {8, 4}, {7, 7}};
  const int kd[4] = {10, 10, 20, 20};
  const double xi[4] = {0.5, 1.0, 0.5, 1.0};
  int index = 0;
  for (int seed = 0; seed < 2; ++seed) {
    for (int c = 0; c < 4; ++c) {
      Json params = KdXi(kd[c], xi[c]);
      params["sensors.seed"] = seed;
      v.push_back(Variant(index++, params, ah[c][seed]));
    }
  }
  return WriteSummary(
      dir, Summary(v, {"controller.kd", "controller.xi1", "sensors.seed"}));
}

TEST(PivotTest, CellsThatPrintAlikeAreAllBest) {
  TempDir dir;
  std::vector<Json> v = {Variant(0, KdXi(10, 0.5), 2.00002),
                         Variant(1, KdXi(20, 0.5), 2.00001),
                         Variant(2, KdXi(30, 0.5), 2.001)};
  std::string file = WriteSummary(dir, Summary(v));
  std::string t =
      PivotTable(file, Opts("controller.kd"), TableFormat::kMarkdown);
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "**2**"}));
  EXPECT_EQ(RowOf(t, "20"), (std::vector<std::string>{"20", "**2**"}));
  EXPECT_EQ(RowOf(t, "30"), (std::vector<std::string>{"30", "2.001"}));
}

TEST(PivotTest, SeveralVariantsPerCellMean) {
  TempDir dir;
  std::string file = Seeds(dir);
  std::string t = PivotTable(file, Opts("controller.kd", "controller.xi1"),
                             TableFormat::kMarkdown);
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "**2**", "4"}));
  EXPECT_EQ(RowOf(t, "20"), (std::vector<std::string>{"20", "6", "7"}));
  EXPECT_NE(t.find("\ncells: mean of 2 variants each\n"), std::string::npos)
      << t;
}

TEST(PivotTest, SeveralVariantsPerCellMinAndMax) {
  TempDir dir;
  std::string file = Seeds(dir);
  PivotOptions o = Opts("controller.kd", "controller.xi1");
  o.aggregate = Aggregate::kMin;
  std::string t = PivotTable(file, o, TableFormat::kMarkdown);
  EXPECT_NE(t.find("## ah (min over ok variants;"), std::string::npos) << t;
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "**1**", "2"}));
  EXPECT_EQ(RowOf(t, "20"), (std::vector<std::string>{"20", "4", "7"}));
  EXPECT_NE(t.find("cells: min of 2 variants each"), std::string::npos);

  o.aggregate = Aggregate::kMax;
  t = PivotTable(file, o, TableFormat::kMarkdown);
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "**3**", "6"}));
  EXPECT_EQ(RowOf(t, "20"), (std::vector<std::string>{"20", "8", "7"}));
}

TEST(PivotTest, Ci95CellsAreTheMeanAndTheStudentTHalfWidth) {
  TempDir dir;
  std::string file = Seeds(dir);
  PivotOptions o = Opts("controller.kd", "controller.xi1");
  o.aggregate = Aggregate::kCi95;
  std::string t = PivotTable(file, o, TableFormat::kMarkdown);
  // Two variants a cell: h = t(0.975, 1) * sd / sqrt(2) = 12.706 |a - b| / 2.
  auto cell = [](double mean, double spread) {
    return FormatNumber(mean, kTableDigits) + " ± " +
           FormatNumber(12.706 * spread / 2.0, kTableDigits);
  };
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{
                                "10", "**" + cell(2, 2) + "**", cell(4, 4)}));
  EXPECT_EQ(RowOf(t, "20"),
            (std::vector<std::string>{"20", cell(6, 4), cell(7, 0)}));
  EXPECT_NE(t.find("## ah (mean ± 95 % interval over ok variants;"),
            std::string::npos)
      << t;
  EXPECT_EQ(ParseAggregate("ci95"), Aggregate::kCi95);
}

TEST(PivotTest, OneDAggregatesOverTheOtherPaths) {
  TempDir dir;
  std::string file = Seeds(dir);
  EXPECT_EQ(PivotTable(file, Opts("controller.kd"), TableFormat::kMarkdown),
            "## ah (mean over ok variants; rows controller.kd; best = "
            "lowest)\n"
            "\n"
            "| controller.kd | ah    |\n"
            "| ------------- | ----- |\n"
            "| 10            | **3** |\n"
            "| 20            | 6.5   |\n"
            "\n"
            "cells: mean of 4 variants each\n");
}

TEST(PivotTest, OkOnlyLeavesOutADivergedVariant) {
  TempDir dir;
  auto v = Grid();
  // Smallest value of all, but diverged; kd=30 has only a diverged variant.
  v.push_back(Variant(4, KdXi(10, 0.5), 0.1, nullptr, "diverged"));
  v.push_back(Variant(5, KdXi(30, 0.5), 1.0, nullptr, "diverged"));
  std::string file = WriteSummary(dir, Summary(v));
  PivotOptions o = Opts("controller.kd", "controller.xi1");
  std::string t = PivotTable(file, o, TableFormat::kMarkdown);
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "3", "4"}));
  EXPECT_EQ(RowOf(t, "20"), (std::vector<std::string>{"20", "**2.5**", "5"}));
  // The value still gets its row, empty.
  EXPECT_EQ(RowOf(t, "30"), (std::vector<std::string>{"30", "-", "-"}));
  EXPECT_NE(t.find("cells: mean of 1 variant each"), std::string::npos);

  o.ok_only = false;
  t = PivotTable(file, o, TableFormat::kMarkdown);
  EXPECT_NE(t.find("(mean over all variants;"), std::string::npos) << t;
  // (3 + 0.1) / 2 at (10, 0.5); the diverged-only kd=30 is now the best.
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "1.55", "4"}));
  EXPECT_EQ(RowOf(t, "30"), (std::vector<std::string>{"30", "**1**", "-"}));
  EXPECT_NE(t.find("cells: mean of 1 to 2 variants"), std::string::npos);
}

TEST(PivotTest, StatusAsRows) {
  TempDir dir;
  auto v = Grid();
  v.push_back(Variant(4, KdXi(10, 0.5), 9.0, nullptr, "diverged"));
  std::string file = WriteSummary(dir, Summary(v));
  PivotOptions o = Opts("status", "controller.xi1");
  o.ok_only = false;
  std::string t = PivotTable(file, o, TableFormat::kMarkdown);
  EXPECT_EQ(RowOf(t, "ok"),
            (std::vector<std::string>{"ok", "**2.75**", "4.5"}));
  EXPECT_EQ(RowOf(t, "diverged"),
            (std::vector<std::string>{"diverged", "9", "-"}));
}

TEST(PivotTest, NullMetricValuesAreIgnored) {
  TempDir dir;
  // settling_time_s: (10, 0.5) has 1 and null, (20, 0.5) only null.
  auto v = Grid();
  v.push_back(Variant(4, KdXi(10, 0.5), 3.0, nullptr));
  std::string file = WriteSummary(dir, Summary(v));
  PivotOptions o = Opts("controller.kd", "controller.xi1");
  o.metrics = {"settling_time_s"};
  std::string t = PivotTable(file, o, TableFormat::kMarkdown);
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "1", "2"}));
  EXPECT_EQ(RowOf(t, "20"), (std::vector<std::string>{"20", "-", "**0.5**"}));
  EXPECT_NE(t.find("cells: mean of 1 variant each"), std::string::npos) << t;

  // A metric that is null everywhere: every cell empty, nothing bold.
  o.metrics = {"windows.after_change.ah"};
  t = PivotTable(file, o, TableFormat::kMarkdown);
  EXPECT_EQ(RowOf(t, "10"), (std::vector<std::string>{"10", "-", "-"}));
  EXPECT_EQ(t.find("**"), std::string::npos);
  EXPECT_NE(t.find("cells: no values"), std::string::npos);
}

TEST(PivotTest, OneTablePerMetricInTheGivenOrder) {
  TempDir dir;
  std::string file = WriteSummary(dir, Summary(Grid()));
  PivotOptions o = Opts("controller.kd", "controller.xi1");
  o.metrics = {"settling_time_s", "ah"};
  std::string t = PivotTable(file, o, TableFormat::kMarkdown);
  size_t first = t.find("## settling_time_s (");
  size_t second = t.find("\n\n## ah (");
  ASSERT_NE(first, std::string::npos) << t;
  ASSERT_NE(second, std::string::npos) << t;
  EXPECT_EQ(first, 0u);
  EXPECT_LT(first, second);
  // The bold cell of each table is its own best.
  EXPECT_NE(t.substr(0, second).find("**0.5**"), std::string::npos);
  EXPECT_NE(t.substr(second).find("**2.5**"), std::string::npos);
}

TEST(PivotTest, CsvShape) {
  TempDir dir;
  std::string file = WriteSummary(dir, Summary(Grid()));
  PivotOptions o = Opts("controller.kd", "controller.xi1");
  o.metrics = {"settling_time_s", "ah"};
  EXPECT_EQ(PivotTable(file, o, TableFormat::kCsv),
            "# settling_time_s (mean over ok variants; rows controller.kd, "
            "columns controller.xi1; best = lowest)\n"
            "controller.kd \\ controller.xi1,0.5,1\n"
            "10,1,2\n"
            "20,,0.5\n"
            "# cells: mean of 1 variant each\n"
            "# best: 0.5 at controller.kd=20, controller.xi1=1\n"
            "\n"
            "# ah (mean over ok variants; rows controller.kd, columns "
            "controller.xi1; best = lowest)\n"
            "controller.kd \\ controller.xi1,0.5,1\n"
            "10,3,4\n"
            "20,2.5,5\n"
            "# cells: mean of 1 variant each\n"
            "# best: 2.5 at controller.kd=20, controller.xi1=0.5\n");
}

TEST(PivotTest, CsvOneDNamesTiedBestCells) {
  TempDir dir;
  std::vector<Json> v = {Variant(0, KdXi(10, 0.5), 2.0),
                         Variant(1, KdXi(20, 0.5), 3.0),
                         Variant(2, KdXi(30, 0.5), 2.0)};
  std::string file = WriteSummary(dir, Summary(v));
  EXPECT_EQ(PivotTable(file, Opts("controller.kd"), TableFormat::kCsv),
            "# ah (mean over ok variants; rows controller.kd; best = "
            "lowest)\n"
            "controller.kd,ah\n"
            "10,2\n"
            "20,3\n"
            "30,2\n"
            "# cells: mean of 1 variant each\n"
            "# best: 2 at controller.kd=10; controller.kd=30\n");
}

TEST(PivotTest, LatexShape) {
  TempDir dir;
  std::string file = WriteSummary(dir, Summary(Grid()));
  PivotOptions o = Opts("controller.kd", "controller.xi1");
  o.metrics = {"settling_time_s"};
  EXPECT_EQ(PivotTable(file, o, TableFormat::kLatex),
            "% settling_time_s (mean over ok variants; rows controller.kd, "
            "columns controller.xi1; best = lowest)\n"
            "\\begin{tabular}{lrr}\n"
            "\\hline\n"
            "controller.kd \\textbackslash{} controller.xi1 & 0.5 & 1 \\\\\n"
            "\\hline\n"
            "10 & 1 & 2 \\\\\n"
            "20 & - & \\textbf{0.5} \\\\\n"
            "\\hline\n"
            "\\end{tabular}\n"
            "% cells: mean of 1 variant each\n");
}

TEST(PivotTest, LatexOneDEscapesTheMetricName) {
  TempDir dir;
  std::string file = WriteSummary(dir, Summary(Grid()));
  PivotOptions o = Opts("controller.xi1");
  o.metrics = {"settling_time_s"};
  std::string t = PivotTable(file, o, TableFormat::kLatex);
  EXPECT_NE(t.find("controller.xi1 & settling\\_time\\_s \\\\\n"),
            std::string::npos)
      << t;
  // xi1 = 0.5: 1 (null ignored); xi1 = 1: mean of 2 and 0.5.
  EXPECT_NE(t.find("\n0.5 & \\textbf{1} \\\\\n1 & 1.25 \\\\\n"),
            std::string::npos)
      << t;
}

TEST(PivotTest, AxisValuesInFirstAppearanceOrderAndPrinted) {
  TempDir dir;
  std::vector<Json> v = {
      Variant(0, {{"controller.kd", 300}, {"plant.name", "soft"}}, 1.0),
      Variant(1, {{"controller.kd", 123456}, {"plant.name", "stiff"}}, 2.0),
      Variant(2, {{"controller.kd", 0.333333}, {"plant.name", "soft"}}, 3.0)};
  std::string file =
      WriteSummary(dir, Summary(v, {"controller.kd", "plant.name"}));
  std::string t = PivotTable(file, Opts("controller.kd", "plant.name"),
                             TableFormat::kMarkdown);
  // Integers exactly, floats at %.4g, strings as they are; no re-sorting.
  EXPECT_EQ(RowOf(t, "controller.kd \\ plant.name"),
            (std::vector<std::string>{"controller.kd \\ plant.name", "soft",
                                      "stiff"}));
  size_t a = t.find("| 300 "), b = t.find("| 123456 "), c = t.find("| 0.3333 ");
  ASSERT_NE(a, std::string::npos) << t;
  ASSERT_NE(b, std::string::npos) << t;
  ASSERT_NE(c, std::string::npos) << t;
  EXPECT_LT(a, b);
  EXPECT_LT(b, c);
}

TEST(PivotTest, ValuesThatWouldPrintAlikeArePrintedInFull) {
  TempDir dir;
  std::vector<Json> v = {Variant(0, KdXi(0.12341, 1), 1.0),
                         Variant(1, KdXi(0.12342, 1), 2.0)};
  std::string file = WriteSummary(dir, Summary(v));
  std::string t = PivotTable(file, Opts("controller.kd"), TableFormat::kCsv);
  EXPECT_NE(t.find("\n0.12341,1\n0.12342,2\n"), std::string::npos) << t;
}

TEST(PivotTest, AcceptsASweepFolderAndPlainJsonWithHeadLast) {
  TempDir dir;
  WriteSummary(dir, Summary(Grid()));
  std::string from_folder = PivotTable(
      dir.path(), Opts("controller.kd", "controller.xi1"), TableFormat::kCsv);
  EXPECT_NE(from_folder.find("\n20,2.5,5\n"), std::string::npos) << from_folder;

  // Any JSON layout works, even variants before the head.
  Json variants = Grid();
  Json head = {{"paths", kPaths}, {"metrics", kMetrics}};
  std::string file =
      dir.Write("other.json", "{\"variants\": " + variants.dump(2) +
                                  ",\n \"head\": " + head.dump(2) + "}");
  EXPECT_EQ(PivotTable(file, Opts("controller.kd", "controller.xi1"),
                       TableFormat::kCsv),
            from_folder);
}

TEST(PivotTest, ParseAggregate) {
  EXPECT_EQ(ParseAggregate("mean"), Aggregate::kMean);
  EXPECT_EQ(ParseAggregate("min"), Aggregate::kMin);
  EXPECT_EQ(ParseAggregate("max"), Aggregate::kMax);
  InputError e = ErrorOf([] { ParseAggregate("median"); });
  EXPECT_EQ(e.file(), "--agg");
  EXPECT_NE(e.message().find("\"median\""), std::string::npos);
  EXPECT_NE(e.message().find("mean, min, max or ci95"), std::string::npos);
}

TEST(PivotTest, ErrorUnknownRowsOrColsListsTheSweptPaths) {
  TempDir dir;
  std::string file = WriteSummary(dir, Summary(Grid()));
  InputError e = ErrorOf(
      [&] { PivotTable(file, Opts("controller.kp"), TableFormat::kMarkdown); });
  EXPECT_EQ(e.file(), "--rows");
  EXPECT_NE(e.message().find("\"controller.kp\""), std::string::npos);
  EXPECT_NE(e.message().find("swept paths: controller.kd, controller.xi1"),
            std::string::npos)
      << e.what();

  e = ErrorOf([&] {
    PivotTable(file, Opts("controller.kd", "plant.mass"),
               TableFormat::kMarkdown);
  });
  EXPECT_EQ(e.file(), "--cols");
  EXPECT_NE(e.message().find("\"plant.mass\""), std::string::npos);
  EXPECT_NE(e.message().find("controller.xi1"), std::string::npos);

  e = ErrorOf([&] { PivotTable(file, Opts(""), TableFormat::kMarkdown); });
  EXPECT_EQ(e.file(), "--rows");
}

TEST(PivotTest, ErrorRowsEqualCols) {
  TempDir dir;
  std::string file = WriteSummary(dir, Summary(Grid()));
  InputError e = ErrorOf([&] {
    PivotTable(file, Opts("controller.kd", "controller.kd"),
               TableFormat::kMarkdown);
  });
  EXPECT_EQ(e.file(), "--cols");
  EXPECT_NE(e.message().find("same as --rows"), std::string::npos);
}

TEST(PivotTest, ErrorUnknownMetricListsTheMetrics) {
  TempDir dir;
  std::string file = WriteSummary(dir, Summary(Grid()));
  PivotOptions o = Opts("controller.kd");
  o.metrics = {"ah", "overshoot"};
  InputError e = ErrorOf([&] { PivotTable(file, o, TableFormat::kMarkdown); });
  EXPECT_EQ(e.file(), "--metric");
  EXPECT_NE(e.message().find("\"overshoot\""), std::string::npos);
  EXPECT_NE(
      e.message().find("metrics: ah, settling_time_s, windows.after_change.ah"),
      std::string::npos)
      << e.what();
}

TEST(PivotTest, ErrorNonNumericMetric) {
  TempDir dir;
  auto v = Grid();
  v[1]["metrics"]["ah"] = "n/a";
  std::string file = WriteSummary(dir, Summary(v));
  InputError e = ErrorOf(
      [&] { PivotTable(file, Opts("controller.kd"), TableFormat::kMarkdown); });
  EXPECT_EQ(e.file(), "--metric");
  EXPECT_NE(e.message().find("variants.1.metrics"), std::string::npos)
      << e.what();
}

TEST(PivotTest, ErrorUnreadableSummary) {
  TempDir dir;
  InputError e = ErrorOf([&] {
    PivotTable(dir.File("nope.json"), Opts("controller.kd"),
               TableFormat::kMarkdown);
  });
  EXPECT_EQ(e.file(), dir.File("nope.json"));
  EXPECT_NE(e.message().find("cannot open"), std::string::npos);

  // A folder without a summary.
  e = ErrorOf([&] {
    PivotTable(dir.path(), Opts("controller.kd"), TableFormat::kMarkdown);
  });
  EXPECT_EQ(e.file(), dir.path());
  EXPECT_NE(e.message().find("no summary.json"), std::string::npos);
}

TEST(PivotTest, ErrorInvalidJsonNamesFileAndLine) {
  TempDir dir;
  std::string text = Summary(Grid());
  // The first variant, on line 3, loses the quotes around its status.
  text.replace(text.find("\"status\":\"ok\""), 13, "\"status\":ok");
  std::string file = WriteSummary(dir, text);
  InputError e = ErrorOf(
      [&] { PivotTable(file, Opts("controller.kd"), TableFormat::kMarkdown); });
  EXPECT_EQ(e.file(), file);
  EXPECT_NE(e.message().find("invalid JSON at line 3"), std::string::npos)
      << e.what();
}

TEST(PivotTest, ErrorMalformedSummaryNamesThePath) {
  TempDir dir;
  auto v = Grid();
  v[1]["status"] = 3;
  std::string file = dir.Write("bad_status.json", Summary(v));
  InputError e = ErrorOf(
      [&] { PivotTable(file, Opts("controller.kd"), TableFormat::kMarkdown); });
  EXPECT_EQ(e.file(), file);
  EXPECT_EQ(e.path(), "variants.1.status");

  v = Grid();
  v[2]["params"].erase("controller.xi1");
  file = dir.Write("no_param.json", Summary(v));
  e = ErrorOf([&] {
    PivotTable(file, Opts("controller.xi1"), TableFormat::kMarkdown);
  });
  EXPECT_EQ(e.path(), "variants.2.params");
  EXPECT_NE(e.message().find("controller.xi1"), std::string::npos);

  file = dir.Write("no_head.json", "{\"variants\": []}");
  e = ErrorOf(
      [&] { PivotTable(file, Opts("controller.kd"), TableFormat::kMarkdown); });
  EXPECT_EQ(e.path(), "head");

  file = dir.Write("bad_paths.json",
                   "{\"head\": {\"paths\": \"kd\", \"metrics\": []}, "
                   "\"variants\": []}");
  e = ErrorOf(
      [&] { PivotTable(file, Opts("controller.kd"), TableFormat::kMarkdown); });
  EXPECT_EQ(e.path(), "head.paths");

  file = dir.Write("no_variants.json",
                   "{\"head\": {\"paths\": [\"kd\"], \"metrics\": [\"ah\"]}}");
  e = ErrorOf([&] { PivotTable(file, Opts("kd"), TableFormat::kMarkdown); });
  EXPECT_EQ(e.path(), "variants");

  file = dir.Write("array.json", "[1, 2]");
  e = ErrorOf([&] { PivotTable(file, Opts("kd"), TableFormat::kMarkdown); });
  EXPECT_EQ(e.file(), file);
  EXPECT_EQ(e.path(), "(top level)");

  // Every message is one line.
  EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
}

}  // namespace
}  // namespace ortholab
