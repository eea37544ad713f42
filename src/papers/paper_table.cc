#include "papers/paper_table.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>

#include "core/error.h"
#include "core/files.h"
#include "core/json_reader.h"
#include "core/text.h"
#include "experiment/runner.h"
#include "papers/verdict.h"
#include "report/result.h"
#include "report/results_dir.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

struct Column {
  std::string key, label;
};
struct Row {
  std::string controller, experiment;
  std::map<std::string, std::optional<double>> paper;
  std::optional<double> paper_ah;  // as printed
};
struct PaperTable {
  std::string title, note;
  std::vector<Column> columns;
  bool ah = false;  // recompute the paper's AH from its own weights
  std::vector<Row> rows;
};
struct Layout {
  std::string title, source;
  std::array<double, 3> weights = {0.3, 0.5, 0.2};
  std::vector<std::string> ah_keys = {"overshoot_pct", "steady_error",
                                      "settling_time_s"};
  std::vector<PaperTable> tables;
};

std::optional<double> OptionalValue(const Json& v, const std::string& file,
                                    const std::string& path) {
  if (v.is_null()) return std::nullopt;
  return JsonReader::AsNumber(v, file, path);
}

Layout ReadLayout(const std::string& file) {
  Json doc = ReadJsonFile(file);
  JsonReader r(doc, file, "");
  Layout l;
  l.title = r.RequiredString("title");
  l.source = r.String("source", "");
  std::vector<double> w =
      r.NumberArray("weights", {0.3, 0.5, 0.2}, 3, Range::NonNegative());
  std::copy(w.begin(), w.end(), l.weights.begin());
  ForEachListed(r, "tables", [&](JsonReader& tr) {
    PaperTable pt;
    pt.title = tr.RequiredString("title");
    pt.note = tr.String("note", "");
    pt.ah = tr.Bool("ah", false);
    ForEachListed(tr, "columns", [&](JsonReader& cr) {
      Column col{cr.RequiredString("key"), cr.RequiredString("label")};
      ValidateResultKey(col.key, file, cr.PathOf("key"));
      pt.columns.push_back(col);
    });
    ForEachListed(tr, "rows", [&](JsonReader& rr) {
      Row row;
      row.controller = rr.RequiredString("controller");
      row.experiment = rr.RequiredString("experiment");
      if (const Json* paper = rr.Optional("paper"); paper != nullptr) {
        JsonReader pr(*paper, file, rr.PathOf("paper"));
        for (const auto& col : pt.columns) {
          if (const Json* v = pr.Optional(col.key); v != nullptr) {
            row.paper[col.key] = OptionalValue(*v, file, pr.PathOf(col.key));
          }
        }
        pr.Finish();
      }
      if (const Json* ah = rr.Optional("paper_ah"); ah != nullptr) {
        row.paper_ah = OptionalValue(*ah, file, rr.PathOf("paper_ah"));
      }
      if (!row.paper_ah) {
        auto it = row.paper.find("ah");
        if (it != row.paper.end()) row.paper_ah = it->second;
      }
      pt.rows.push_back(row);
    });
    l.tables.push_back(pt);
  });
  r.Finish();
  return l;
}

// The specs below `dir` by their "name" (the simulation protocol's specs
// live in subfolders, named sim_t1_adaptive etc.), read once; the first in
// path order wins. Layouts, claims, sweeps and thresholds are left out.
std::map<std::string, std::string> SpecFilesByName(const std::string& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const fs::path& p = it->path();
    const std::string base = p.filename().string();
    if (!it->is_regular_file() || p.extension() != ".json" ||
        base == "paper_tables.json" || base == "claims.json" ||
        base.find("sweep") != std::string::npos ||
        base.find("thresholds") != std::string::npos)
      continue;
    files.push_back(p.string());
  }
  std::sort(files.begin(), files.end());
  std::map<std::string, std::string> out;
  for (const std::string& f : files) {
    Json doc;
    try {
      doc = ReadJsonFile(f);
    } catch (const InputError&) {
      continue;
    }
    if (doc.is_object() && doc.contains("name") && doc["name"].is_string())
      out.emplace(doc["name"].get<std::string>(), f);
  }
  return out;
}

// Results by experiment name: from the folders, or by running the specs.
std::map<std::string, Json> GatherResults(
    const std::string& dir, const std::vector<std::string>& names,
    const std::vector<std::string>& results_dirs) {
  std::map<std::string, Json> out;
  if (!results_dirs.empty()) {
    for (const auto& rec : CollectResults(results_dirs)) {
      out[rec.result["experiment"].get<std::string>()] = rec.result;
    }
    for (const auto& name : names) {
      if (!out.count(name)) {
        throw InputError(
            "", "",
            "no result for experiment '" + name + "' in the results folders");
      }
    }
    return out;
  }
  std::map<std::string, ModelPtr> models;  // one load per MJCF file
  std::optional<std::map<std::string, std::string>> by_name;
  for (const auto& name : names) {
    if (out.count(name)) continue;
    // DIR/<name>.json, else the spec below DIR that has that name.
    std::string file = (fs::path(dir) / (name + ".json")).string();
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) {
      if (!by_name) by_name = SpecFilesByName(dir);
      auto it = by_name->find(name);
      file = it == by_name->end() ? "" : it->second;
    }
    if (file.empty()) {
      throw InputError((fs::path(dir) / (name + ".json")).string(), "",
                       "no spec named '" + name + "' in " + dir);
    }
    ExperimentSpec spec = LoadExperiment(file);
    ModelPtr& model = models[spec.model_path];
    if (!model) model = LoadExperimentModel(spec);
    out[name] = ResultJson(spec, RunExperiment(spec, model.get()));
  }
  return out;
}

std::string Cell(const std::optional<double>& v) {
  return v ? FormatNumber(*v, kTableDigits) : "-";
}

std::optional<double> Ours(const Json& result, const std::string& key) {
  const Json* v = FindResultValue(result, key);
  if (v == nullptr || !v->is_number()) return std::nullopt;
  return v->get<double>();
}

}  // namespace

bool HasPaperTables(const std::string& dir) {
  std::error_code ec;
  return fs::is_regular_file(fs::path(dir) / "paper_tables.json", ec);
}

std::string PaperTables(const std::string& dir,
                        const std::vector<std::string>& results_dirs,
                        TableFormat format, VerdictView verdicts) {
  const std::string file = (fs::path(dir) / "paper_tables.json").string();
  Layout layout = ReadLayout(file);
  const std::string claims_file = (fs::path(dir) / "claims.json").string();
  const bool has_claims = HasClaims(dir);
  std::vector<std::string> names;
  for (const auto& t : layout.tables) {
    for (const auto& row : t.rows) names.push_back(row.experiment);
  }
  if (has_claims) {
    for (const auto& name : ClaimExperiments(claims_file))
      names.push_back(name);
  }
  std::map<std::string, Json> results = GatherResults(dir, names, results_dirs);

  std::string out;
  auto heading = [&](const std::string& text) {
    if (format == TableFormat::kMarkdown) return "## " + text + "\n\n";
    if (format == TableFormat::kCsv) return "# " + text + "\n";
    return "% " + text + "\n";
  };
  if (format == TableFormat::kMarkdown) out += "# " + layout.title + "\n\n";
  if (format == TableFormat::kMarkdown && !layout.source.empty()) {
    out += layout.source + "\n\n";
  }
  for (const auto& t : layout.tables) {
    std::vector<std::string> header = {"controller", "status"};
    for (const auto& c : t.columns) {
      header.push_back(c.label + " (ours)");
      header.push_back(c.label + " (paper)");
    }
    if (t.ah) {
      header.push_back("paper AH recomputed");
      header.push_back("paper AH check");
    }
    std::vector<std::vector<std::string>> rows;
    for (const auto& row : t.rows) {
      const Json& result = results.at(row.experiment);
      std::vector<std::string> cells = {
          row.controller, result.value("status", std::string("?"))};
      for (const auto& c : t.columns) {
        cells.push_back(Cell(Ours(result, c.key)));
        auto it = row.paper.find(c.key);
        cells.push_back(it == row.paper.end() ? "-" : Cell(it->second));
      }
      if (t.ah) {
        // AH from the paper's own M_p, e_ss and t_s with its weights.
        std::optional<double> recomputed = 0.0;
        for (int k = 0; k < 3; ++k) {
          auto it = row.paper.find(layout.ah_keys[k]);
          if (it == row.paper.end() || !it->second) {
            recomputed.reset();
            break;
          }
          *recomputed += layout.weights[k] * *it->second;
        }
        cells.push_back(Cell(recomputed));
        if (!recomputed || !row.paper_ah) {
          cells.push_back("-");
        } else if (std::fabs(*recomputed - *row.paper_ah) > 0.005) {
          cells.push_back("printed " +
                          FormatNumber(*row.paper_ah, kTableDigits) +
                          " disagrees");
        } else {
          cells.push_back("agrees");
        }
      }
      rows.push_back(std::move(cells));
    }
    out += heading(t.title) + TextTable(header, rows, format);
    if (!t.note.empty() && format == TableFormat::kMarkdown)
      out += "\n" + t.note + "\n";
    out += "\n";
  }
  if (has_claims) {
    ResultLookup lookup = [&](const std::string& name,
                              std::string& why) -> const Json* {
      auto it = results.find(name);
      if (it != results.end()) return &it->second;
      why = "no result for experiment '" + name + "'";
      return nullptr;
    };
    const std::string title = ClaimsTitle(claims_file);
    const std::vector<ClaimVerdict> rows = ComputeVerdicts(claims_file, lookup);
    if (verdicts == VerdictView::kFull) {
      out += VerdictTable(title, rows, format);
    } else {
      out += VerdictSummary(title, rows, format);
    }
    if (verdicts == VerdictView::kSummaryAndFull) {
      if (format == TableFormat::kMarkdown) out += "\n";
      out += VerdictTable(title + kVerdictsEveryRow, rows, format);
    }
  }
  return out;
}

void SetPaperTables(ReportOptions* o) {
  o->has_paper_tables = HasPaperTables;
  o->paper_tables = [](const std::string& dir, const std::string& results) {
    return PaperTables(dir, {results}, TableFormat::kMarkdown,
                       VerdictView::kSummaryAndFull);
  };
}

}  // namespace ortholab
