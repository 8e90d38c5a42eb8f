// The report's SVG plots: learning curves, maze evaluation paths and performance profiles.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "reports/aggregate.h"
#include "reports/run_folders.h"

namespace afb::reports {

// SVG plot of curves (mean line, ±std band), one colour per method; the legend names the method
// and the curve's note under it.
std::string CurvesSvg(const std::vector<Curve>& curves, std::string_view title,
                      std::string_view y_label);

// Performance profiles: per method, the fraction of runs scoring above each threshold tau (line)
// and its 95% interval (shaded band); tau on the x axis, 0 to 1 on the y axis.
struct ProfileCurve {
  std::string method;
  std::vector<ProfilePoint> points;  // ascending tau
};
std::string PerformanceProfileSvg(const std::vector<ProfileCurve>& curves, std::string_view title,
                                  std::string_view x_label);

// The smallest of 1, 2 or 5 times a power of ten that is at least `raw` (> 0): a tick spacing.
double NiceStep(double raw);

// One method's panel of a trajectories plot.
struct TrajectoryPanel {
  std::string method;
  int seed = 0;  // -1: a path that is not a seed's (the panel is labelled by method alone)
  std::vector<TrajectoryPoint> points;
  std::string note{};  // after the method in the panel's title (" shared"), or empty
};
// The maze of `env` ("maze2d-umaze", "antmaze-medium", ...) once per panel, with each panel's
// paths (episode 0 drawn bold) and episode 0's planner targets as dots, and `caption` under
// them (empty: the final evaluation's caption). Throws afb::Error for an env without a maze.
std::string TrajectoriesSvg(const std::string& env, const std::string& title,
                            const std::vector<TrajectoryPanel>& panels,
                            const std::string& caption = "");

}  // namespace afb::reports
