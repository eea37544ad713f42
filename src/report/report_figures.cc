#include "report/report_figures.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/text.h"
#include "report/table.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

bool Has(const std::vector<std::string>& columns, const std::string& name) {
  for (const std::string& c : columns) {
    if (c == name) return true;
  }
  return false;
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

}  // namespace

const Json& Member(const Json& j, const std::string& key) {
  static const Json kNull;
  if (!j.is_object()) return kNull;
  auto it = j.find(key);
  return it == j.end() ? kNull : *it;
}

std::vector<std::string> TraceColumns(const std::string& dir) {
  std::ifstream in(fs::path(dir) / "trace.csv");
  std::string header;
  if (!in || !std::getline(in, header)) return {};
  std::vector<std::string> columns;
  std::string cell;
  for (char c : header) {
    if (c == ',') {
      columns.emplace_back(Trim(cell));
      cell.clear();
    } else {
      cell += c;
    }
  }
  columns.emplace_back(Trim(cell));
  return columns;
}

std::vector<FigurePlan> RunFigures(const std::string& id,
                                   const std::string& dir, const Json& result,
                                   const std::vector<std::string>& columns) {
  std::string base = id;
  for (char& c : base) {
    if (c == '/') c = '_';
  }
  const Json& spec = Member(result, "spec");
  const Json& controller = Member(spec, "controller");
  const Json& inner = Member(controller, "inner");
  const Json& metrics_spec = Member(spec, "metrics");
  const std::string type = controller.value("type", "");
  const std::string signal =
      metrics_spec.is_object() ? metrics_spec.value("signal", "") : "";
  const bool joints = Member(controller, "position_signals").is_array() ||
                      Member(inner, "position_signals").is_array();
  const Json& hand = Member(Member(spec, "environment"), "hand");

  std::vector<FigurePlan> plans;
  auto add = [&](const std::string& kind, std::vector<std::string> args,
                 const std::string& caption) {
    FigurePlan p;
    p.kind = kind;
    p.args = {dir};
    p.args.insert(p.args.end(), args.begin(), args.end());
    p.file = base + (plans.empty() ? "" : "_" + kind) + ".png";
    p.caption = caption + " of " + id;
    plans.push_back(std::move(p));
  };
  if (type == "admittance") {
    const std::string force =
        Has(columns, "hand_force") ? "hand_force" : signal;
    if (!force.empty() && Has(columns, force)) {
      add("interaction", {"--signal", force}, "hand force");
    }
    if (hand.is_object() && Has(columns, "ee_pos_x") &&
        Has(columns, "ee_pos_y")) {
      add("path", {}, "end-effector path");
    }
    return plans;
  }
  if (joints) {
    std::vector<std::string> args;
    const Json* band = nullptr;
    const Json& metrics = Member(result, "metrics");
    if (metrics.is_object() && metrics.contains("band_abs")) {
      band = &metrics["band_abs"];
    }
    if (band && band->is_number() && band->get<double>() > 0) {
      args = {"--band", FormatNumber(band->get<double>(), kTableDigits)};
    }
    add("joints", args, "joint tracking");
    return plans;
  }
  if (!signal.empty() && Has(columns, signal)) {
    const Json& ref = Member(metrics_spec, "reference");
    std::vector<std::string> args = {"--signal", signal};
    if (ref.is_number()) {
      args.insert(args.end(), {"--reference", ref.dump()});
    } else if (ref.is_string() && Has(columns, ref.get<std::string>())) {
      args.insert(args.end(), {"--reference", ref.get<std::string>()});
    } else {
      return plans;
    }
    add("force", args, "force tracking");
  }
  return plans;
}

std::string FigureDrawer::Draw(const FigurePlan& plan) const {
  std::error_code ec;
  fs::create_directories(figures_dir_, ec);
  const fs::path png = fs::path(figures_dir_) / plan.file;
  // scripts/plot is run as it is (it picks its interpreter itself).
  std::string command = ShellQuote(script_) + " " + ShellQuote(plan.kind);
  for (const std::string& a : plan.args) command += " " + ShellQuote(a);
  command += " --out " + ShellQuote(png.string());
  std::string output;
  const int rc = RunCommand(command, &output);
  if (rc == 0 && fs::is_regular_file(png) && fs::file_size(png) > 0) return "";
  std::string line = output.substr(0, output.find('\n'));
  return line.empty() ? "no output" : line;
}

}  // namespace ortholab
