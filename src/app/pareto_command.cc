// `ortholab tune ... --pareto OBJ1,OBJ2 --points K` (sweep/pareto.h): the
// tune command's options, a tune file's included, drive the front's tunes.
#include <cstdio>

#include "app/commands.h"
#include "sweep/pareto.h"

namespace ortholab {

int CommandPareto(const TuneCommandOptions& o, const ParetoFlags& front) {
  ParetoOptions p;
  p.tune = o.tune;
  if (auto file = ReadTuneFile(p.tune.experiment))
    p.tune = OverlayTuneFlags(std::move(*file), p.tune, o.given);
  p.tune.progress = !o.quiet;
  p.pareto = front.pareto;
  p.points = front.points;
  const ParetoOutcome out = RunPareto(p);
  std::printf("%s", ParetoSummary(out, p.tune.out_dir).c_str());
  return kExitOk;
}

}  // namespace ortholab
