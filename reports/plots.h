// The report's SVG plots: learning curves and maze evaluation paths.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "reports/aggregate.h"
#include "reports/run_folders.h"

namespace afb::reports {

// SVG plot of curves (mean line, ±std band), one colour per method.
std::string CurvesSvg(const std::vector<Curve>& curves, std::string_view title,
                      std::string_view y_label);

// One method's panel of a trajectories plot.
struct TrajectoryPanel {
  std::string method;
  int seed = 0;
  std::vector<TrajectoryPoint> points;
};
// The maze of `env` ("maze2d-umaze", "antmaze-medium", ...) once per panel, with each panel's
// evaluation paths (episode 0 drawn bold) and episode 0's planner targets as dots. Throws
// afb::Error for an env without a maze.
std::string TrajectoriesSvg(const std::string& env, const std::string& title,
                            const std::vector<TrajectoryPanel>& panels);

}  // namespace afb::reports
