#include "papers/paper_table.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "sealed_result.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::TempDir;

void WriteResult(const TempDir& dir, const std::string& name, double mp,
                 double ess, double ts, double ah) {
  Json r = {{"schema_version", 1},
            {"experiment", name},
            {"status", "ok"},
            {"message", ""},
            {"metrics",
             {{"overshoot_pct", mp},
              {"steady_error", ess},
              {"settling_time_s", ts},
              {"ah", ah},
              {"windows", Json::object()}}}};
  testing::WriteSealedResult(dir.File("results/" + name), r);
}

constexpr char kLayout[] = R"({
  "title": "T",
  "tables": [{
    "title": "Table 2", "ah": true,
    "columns": [{"key": "overshoot_pct", "label": "M_p %"},
                {"key": "steady_error", "label": "e_ss N"},
                {"key": "settling_time_s", "label": "t_s s"},
                {"key": "ah", "label": "AH"}],
    "rows": [
      {"controller": "impedance", "experiment": "t2_impedance",
       "paper": {"overshoot_pct": 28, "steady_error": 0, "settling_time_s": 1.9, "ah": 8.58}},
      {"controller": "adaptive", "experiment": "t2_adaptive",
       "paper": {"overshoot_pct": 0, "steady_error": 0, "settling_time_s": 0.9, "ah": 0.18}}]
  }]})";

TEST(PaperTableTest, OursBesideThePapersAndItsAhRecomputed) {
  TempDir dir;
  dir.Write("exp/paper_tables.json", kLayout);
  WriteResult(dir, "t2_impedance", 51.02, 20.36, 7.5, 27.09);
  WriteResult(dir, "t2_adaptive", 0.2, 0.158, 0.0, 0.1393);
  ASSERT_TRUE(HasPaperTables(dir.File("exp")));
  std::string md = PaperTables(dir.File("exp"), {dir.File("results")},
                               TableFormat::kMarkdown);
  // The paper's printed 8.58 is not 0.3*28 + 0.5*0 + 0.2*1.9 = 8.78.
  EXPECT_NE(md.find("| 8.78 "), std::string::npos) << md;
  EXPECT_NE(md.find("printed 8.58 disagrees"), std::string::npos) << md;
  EXPECT_NE(md.find("agrees"), std::string::npos);
  EXPECT_NE(md.find("| 51.02 "), std::string::npos);
  EXPECT_NE(md.find("| 0.1393 "), std::string::npos);
  std::string csv =
      PaperTables(dir.File("exp"), {dir.File("results")}, TableFormat::kCsv);
  EXPECT_NE(csv.find("impedance,ok,51.02,28,20.36,0,7.5,1.9,27.09,8.58,8.78,"),
            std::string::npos)
      << csv;
  std::string tex =
      PaperTables(dir.File("exp"), {dir.File("results")}, TableFormat::kLatex);
  EXPECT_NE(tex.find("\\begin{tabular}"), std::string::npos);
}

// Two claim groups over the two runs: T2's AH (0.1393 against 0.18 +- 0.045
// is reproduced, 27.09 against 8.58 is not), T2's M_p read with a reading
// row, and a calibrated row in group "cal".
constexpr char kClaims[] = R"({"title": "Paper T: verdicts", "claims": [
  {"id": "T2.adaptive.ah", "claim": "AH adaptive", "paper": 0.18,
   "tolerance": {"rel": 0.25},
   "ours": [{"protocol": "sim", "experiment": "t2_adaptive", "metric": "ah",
             "expect": "reproduced"}]},
  {"id": "T2.impedance.ah", "claim": "AH impedance", "paper": 8.58,
   "tolerance": {"rel": 0.25},
   "why": {"text": "ours overshoots twice as much", "table": "T2",
           "window": "whole run", "direction": "above"},
   "ours": [{"protocol": "sim", "experiment": "t2_impedance", "metric": "ah"},
            {"protocol": "sim", "experiment": "t2_adaptive", "metric": "ah",
             "reading": "a slower actuator"}]},
  {"id": "cal.mp", "claim": "M_p", "paper": 51, "tolerance": {"abs": 1},
   "ours": [{"protocol": "sim", "experiment": "t2_impedance",
             "metric": "overshoot_pct", "calibrated": "the gain"}]}]})";

TEST(PaperTableTest, VerdictsAreSummarisedByDefaultAndListedInFullOnRequest) {
  TempDir dir;
  dir.Write("exp/paper_tables.json", kLayout);
  dir.Write("exp/claims.json", kClaims);
  WriteResult(dir, "t2_impedance", 51.02, 20.36, 7.5, 27.09);
  WriteResult(dir, "t2_adaptive", 0.2, 0.158, 0.0, 0.1393);
  const std::vector<std::string> results = {dir.File("results")};
  const std::string counts =
      "3 rows: 1 reproduced, 0 differ, 1 not reproduced, 1 calibrated; "
      "readings (beside the default rows, not counted with them): 1 row: 0 "
      "reproduced, 0 differ, 1 not reproduced, 0 calibrated";
  const std::string md =
      PaperTables(dir.File("exp"), results, TableFormat::kMarkdown);
  EXPECT_NE(md.find("## Paper T: verdicts\n\n" + counts + "\n\n| claim group "),
            std::string::npos)
      << md;
  // Per claim group: rows, reproduced, differs, not reproduced, calibrated,
  // readings, readings reproduced.
  EXPECT_NE(md.find("| T2          | 2    | 1          | 0       | 1        "
                    "      | 0          | 1        | 0                   |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| cal         | 1    | 0          | 0       | 0        "
                    "      | 1          | 0        | 0                   |"),
            std::string::npos)
      << md;
  // One line per default row not reproduced (the reading's is not listed).
  EXPECT_NE(md.find("### Rows not reproduced (1)\n\n| claim "),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| T2.impedance.ah | sim      | 27.09 | 8.58 (+- 2.145) | "
                    "ours overshoots twice as much (ours 27.09 against 8.58 "
                    "+- 2.145) |"),
            std::string::npos)
      << md;
  EXPECT_EQ(md.find("a slower actuator"), std::string::npos) << md;
  EXPECT_EQ(md.find("| verdict "), std::string::npos) << md;

  const std::string full = PaperTables(
      dir.File("exp"), results, TableFormat::kMarkdown, VerdictView::kFull);
  EXPECT_NE(full.find("| verdict "), std::string::npos) << full;
  EXPECT_NE(full.find("| sim; reading: a slower actuator "), std::string::npos)
      << full;
  EXPECT_NE(full.find("\n" + counts + "\n"), std::string::npos) << full;
  EXPECT_EQ(full.find("Rows not reproduced"), std::string::npos) << full;
  EXPECT_EQ(full, PaperTables(dir.File("exp"), results, TableFormat::kMarkdown,
                              VerdictView::kFull));

  // CSV: the same summary, its lines as comments.
  const std::string csv =
      PaperTables(dir.File("exp"), results, TableFormat::kCsv);
  EXPECT_NE(csv.find("# Paper T: verdicts\n# " + counts + "\nclaim group,"),
            std::string::npos)
      << csv;
  EXPECT_NE(csv.find("\nT2,2,1,0,1,0,1,0\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("# Rows not reproduced (1)\nclaim,protocol,"),
            std::string::npos)
      << csv;

  EXPECT_EQ(ParseVerdictView("summary"), VerdictView::kSummary);
  EXPECT_EQ(ParseVerdictView("full"), VerdictView::kFull);
  try {
    ParseVerdictView("all");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--verdicts");
  }
}

TEST(PaperTableTest, MissingResultAndBadLayoutAreInputErrors) {
  TempDir dir;
  dir.Write("exp/paper_tables.json", kLayout);
  WriteResult(dir, "t2_impedance", 1, 1, 1, 1);
  EXPECT_THROW(PaperTables(dir.File("exp"), {dir.File("results")},
                           TableFormat::kMarkdown),
               InputError);
  dir.Write("bad/paper_tables.json", R"({"title": "T", "tables": [{"title": "x",
      "columns": [{"key": "ah", "label": "AH", "unit": "?"}], "rows": []}]})");
  try {
    PaperTables(dir.File("bad"), {dir.File("results")}, TableFormat::kMarkdown);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "tables.0.columns.0.unit");
  }
}

}  // namespace
}  // namespace ortholab
