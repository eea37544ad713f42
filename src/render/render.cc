#include "render/render.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/text.h"

namespace ortholab {
namespace {}  // namespace

RenderResult RenderExperiment(const ExperimentSpec& spec, const mjModel* base,
                              const RenderOptions& o) {
  if (!(o.fps > 0.0) || !std::isfinite(o.fps)) {
    throw InputError(
        "--fps", "",
        "expected a positive frame rate, got " + std::to_string(o.fps));
  }
  if (o.out.empty() && o.frames_dir.empty()) {
    throw InputError("--out", "", "expected an output video or --frames DIR");
  }
  const double dt_s = spec.timestep_s ? *spec.timestep_s : base->opt.timestep;
  const long frame_every = std::max(1L, std::lround(1.0 / (o.fps * dt_s)));
  const MetricsWindow& primary = spec.metrics.primary;

  // The renderer is made before the run, so a bad camera or size fails
  // before anything is simulated; the output is opened at the first frame,
  // after the run loop has checked the spec, so bad input leaves no file.
  // The run itself is the run loop's; frames come from its per-step hook.
  OffscreenRenderer renderer(base, o.width, o.height, o.camera, o.gl);
  if (o.frames_dir.empty()) CheckVideoOutput(o.out, o.width, o.height);
  std::unique_ptr<FrameSink> sink;
  const std::string labels =
      "t (s)\n" + primary.signal + "\n" +
      (primary.reference_value ? std::string("reference") : primary.reference);

  RenderResult result;
  result.frame_fps = 1.0 / (frame_every * dt_s);
  int signal_index = -1, reference_index = -1;
  auto index_of = [](const std::vector<std::string>& columns,
                     const std::string& name) {
    for (size_t i = 0; i < columns.size(); ++i) {
      if (columns[i] == name) return static_cast<int>(i);
    }
    return -1;
  };
  auto draw = [&](const mjModel*, mjData* d, long step,
                  const std::vector<std::string>& columns, const double* row,
                  bool failed) {
    if (step % frame_every != 0 && !failed) return;
    if (!sink) {
      sink = o.frames_dir.empty()
                 ? MakeVideoSink(o.out, o.width, o.height,
                                 1.0 / (frame_every * dt_s))
                 : MakePngSink(o.frames_dir, o.width, o.height);
    }
    if (signal_index < 0) {
      // The run checked before its first step that these columns exist.
      signal_index = index_of(columns, primary.signal);
      if (!primary.reference_value)
        reference_index = index_of(columns, primary.reference);
    }
    const double reference = primary.reference_value ? *primary.reference_value
                                                     : row[reference_index];
    const std::string values = FormatNumber(row[0], kTableDigits) + "\n" +
                               FormatNumber(row[signal_index], kTableDigits) +
                               "\n" + FormatNumber(reference, kTableDigits);
    sink->Write(renderer.Render(d, labels, values));
    ++result.frames;
  };
  RunOutput out = RunExperiment(spec, base, draw);
  if (sink) sink->Close();
  result.status = out.status;
  result.message = out.message;
  result.steps = out.steps;
  return result;
}

}  // namespace ortholab
