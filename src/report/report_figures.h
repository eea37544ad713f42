// The figures of `ortholab report`: which plot fits a run (by its controller,
// its primary signal and its spec), a sweep, a tuning, and drawing them with
// scripts/plot (analysis/README.md) into the page's figures/ folder.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/json_reader.h"

namespace ortholab {

// j[key] when j is an object that has it, else a null.
const Json& Member(const Json& j, const std::string& key);

// One figure to draw: `scripts/plot KIND ARGS... --out figures/FILE`.
struct FigurePlan {
  std::string kind;  // force, joints, interaction, path, heatmap, line, ...
  std::vector<std::string> args;
  std::string file;     // under figures/
  std::string caption;  // the alt text and caption
};

// The figures that fit a run (folder `dir`, result `result`, id `id`) whose
// trace has `columns`:
//   admittance with a hand    interaction (hand force), and the end
//                             effector's path when the trace has ee_pos_x/_y
//   joint tracker             joints, with the window's absolute band
//   (position_signals)
//   anything else             force: the primary signal against its
//                             reference (a column or a constant)
// The first figure is "<id with / as _>.png", the others add "_<kind>".
std::vector<FigurePlan> RunFigures(const std::string& id,
                                   const std::string& dir, const Json& result,
                                   const std::vector<std::string>& columns);

// The column names of DIR/trace.csv's header (empty when it has none).
std::vector<std::string> TraceColumns(const std::string& dir);

// Runs the plotter; returns "" when the figure was drawn, else why not (the
// plotter's first line of output).
class FigureDrawer {
 public:
  // `figures_dir` is created on the first figure.
  FigureDrawer(std::string script, std::string figures_dir)
      : script_(std::move(script)), figures_dir_(std::move(figures_dir)) {}
  std::string Draw(const FigurePlan& plan) const;

 private:
  std::string script_, figures_dir_;
};

}  // namespace ortholab
