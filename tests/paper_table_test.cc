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
