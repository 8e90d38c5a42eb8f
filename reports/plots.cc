#include "reports/plots.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "core/error.h"
#include "envs/maze_layout.h"

namespace afb::reports {
namespace {

// Text for an SVG text node: names and titles may hold &, < or >.
std::string XmlText(std::string_view t) {
  std::string out;
  out.reserve(t.size());
  for (const char c : t) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// A maze drawn in "cell units": (row, col) of the layout, fractional inside a cell.
struct MazeFrame {
  const envs::MazeLayout* layout = nullptr;
  bool antmaze = false;
  // (x, y) of the data -> (col_f, row_f), each cell [c, c+1) x [r, r+1).
  std::pair<double, double> ToCell(double x, double y) const {
    if (antmaze) {
      const Eigen::Vector2d c00 = envs::AntMazeCellCenter(*layout, {0, 0});
      return {(x - c00.x()) / envs::kAntMazeScaling + 0.5,
              (y - c00.y()) / envs::kAntMazeScaling + 0.5};
    }
    const Eigen::Vector2d c00 = envs::Maze2dCellCenter({0, 0});  // x <-> row, y <-> column
    return {y - c00.y() + 0.5, x - c00.x() + 0.5};
  }
};

MazeFrame FrameFor(const std::string& env) {
  MazeFrame f;
  for (const char* size : {"umaze", "medium", "large"}) {
    if (env == fmt::format("maze2d-{}", size)) {
      f.layout = &envs::Maze2dLayout(size);
      return f;
    }
    if (env == fmt::format("antmaze-{}", size)) {
      f.layout = &envs::AntMazeLayout(size);
      f.antmaze = true;
      return f;
    }
  }
  Fail("env '{}' has no maze to draw trajectories on", env);
}

// The report's line plots: a 640 x 400 canvas, the plot area inside these margins, the legend in
// the right margin.
constexpr double kW = 640, kH = 400, kL = 70, kR = 150, kT = 40, kB = 50;

// Data ranges [x0, x1] x [y0, y1] mapped onto the plot area.
struct PlotArea {
  double x0, x1, y0, y1;
  double X(double x) const { return kL + (x - x0) / (x1 - x0) * (kW - kL - kR); }
  double Y(double y) const { return kH - kB - (y - y0) / (y1 - y0) * (kH - kT - kB); }
};

// The canvas, the title and both axes.
std::string PlotStart(std::string_view title) {
  std::string s = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
      "fill=\"white\"/>\n<text x=\"{}\" y=\"22\" font-size=\"14\">{}</text>\n",
      kW, kH, kL, XmlText(title));
  s += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"black\"/>\n", kL,
                   kH - kB, kW - kR);
  s += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\" stroke=\"black\"/>\n", kL, kT,
                   kH - kB);
  return s;
}

// Grid lines and labels at y0, y0 + tick, ..., y0 + ticks * tick.
std::string HorizontalGrid(const PlotArea& a, double tick, int ticks) {
  std::string s;
  for (int i = 0; i <= ticks; ++i) {
    const double yv = a.y0 + tick * i;
    s += fmt::format("<line x1=\"{}\" y1=\"{:.1f}\" x2=\"{}\" y2=\"{:.1f}\" stroke=\"#ddd\"/>\n",
                     kL, a.Y(yv), kW - kR, a.Y(yv));
    s += fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\">{:g}</text>\n", kL - 6,
                     a.Y(yv) + 4, std::abs(yv) < 1e-9 * tick ? 0.0 : yv);
  }
  return s;
}

std::string AxisLabels(std::string_view x_label, std::string_view y_label) {
  return fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
                     (kL + kW - kR) / 2, kH - 12, x_label) +
         fmt::format(
             "<text x=\"16\" y=\"{:.1f}\" transform=\"rotate(-90 16 {:.1f})\" "
             "text-anchor=\"middle\">{}</text>\n",
             (kT + kH - kB) / 2, (kT + kH - kB) / 2, y_label);
}

// A shaded band (polygon points) under its line (polyline points).
std::string BandAndLine(const std::string& band, const std::string& line, const char* color) {
  return fmt::format("<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"0.18\" stroke=\"none\"/>\n",
                     band, color) +
         fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"/>\n",
                     line, color);
}

// A legend entry at line `line` (16 px a line): a colour swatch and the method's name, and a
// `note` under it in small grey type when there is one (the entry then takes two lines).
std::string LegendEntry(size_t line, const std::string& method, const char* color,
                        const std::string& note = "") {
  const double ly = kT + 16 * line;
  std::string s =
      fmt::format("<rect x=\"{}\" y=\"{}\" width=\"12\" height=\"3\" fill=\"{}\"/>\n", kW - kR + 10,
                  ly, color) +
      fmt::format("<text x=\"{}\" y=\"{}\">{}</text>\n", kW - kR + 26, ly + 5, XmlText(method));
  if (!note.empty())
    s += fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"9\" fill=\"#555\">{}</text>\n",
                     kW - kR + 10, ly + 19, XmlText(note));
  return s;
}

}  // namespace

double NiceStep(double raw) {
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  return raw <= mag ? mag : raw <= 2 * mag ? 2 * mag : raw <= 5 * mag ? 5 * mag : 10 * mag;
}

std::string CurvesSvg(const std::vector<Curve>& curves, std::string_view title,
                      std::string_view y_label) {
  double x0 = 0, x1 = 1, y0 = std::numeric_limits<double>::max(), y1 = -y0;
  for (const Curve& c : curves)
    for (const CurvePoint& p : c.points) {
      x1 = std::max(x1, static_cast<double>(p.env_step));
      y0 = std::min(y0, p.mean - p.std);
      y1 = std::max(y1, p.mean + p.std);
    }
  if (!(y1 > y0)) {
    y0 = 0;
    y1 = 1;
  }
  // Round the y range out to "nice" ticks (1, 2 or 5 times a power of ten).
  const double tick = NiceStep((y1 - y0) / 4);
  y0 = std::floor(y0 / tick) * tick;
  y1 = std::ceil(y1 / tick) * tick;
  const int y_ticks = static_cast<int>(std::lround((y1 - y0) / tick));
  const PlotArea area{x0, x1, y0, y1};
  std::string s = PlotStart(title);
  s += HorizontalGrid(area, tick, y_ticks);
  for (int i = 0; i <= 4; ++i) {
    const double xv = x0 + (x1 - x0) * i / 4;
    const std::string xs = xv >= 1e6   ? fmt::format("{:.3g}M", xv / 1e6)
                           : xv >= 1e3 ? fmt::format("{:.3g}k", xv / 1e3)
                                       : fmt::format("{:.3g}", xv);
    s += fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", area.X(xv),
                     kH - kB + 18, xs);
  }
  s += AxisLabels("env steps", y_label);
  // Bands, lines, legend.
  size_t legend_line = 0;
  for (size_t i = 0; i < curves.size(); ++i) {
    const Curve& c = curves[i];
    const char* color = MethodColor(c.method);
    std::string band, line;
    for (const CurvePoint& p : c.points)
      band += fmt::format("{:.1f},{:.1f} ", area.X(p.env_step), area.Y(p.mean + p.std));
    for (auto it = c.points.rbegin(); it != c.points.rend(); ++it)
      band += fmt::format("{:.1f},{:.1f} ", area.X(it->env_step), area.Y(it->mean - it->std));
    for (const CurvePoint& p : c.points)
      line += fmt::format("{:.1f},{:.1f} ", area.X(p.env_step), area.Y(p.mean));
    s += BandAndLine(band, line, color) + LegendEntry(legend_line, c.method, color, c.legend_note);
    legend_line += c.legend_note.empty() ? 1 : 2;
  }
  s += "</svg>\n";
  return s;
}

std::string PerformanceProfileSvg(const std::vector<ProfileCurve>& curves, std::string_view title,
                                  std::string_view x_label) {
  double x0 = std::numeric_limits<double>::max(), x1 = -x0;
  for (const ProfileCurve& c : curves)
    for (const ProfilePoint& p : c.points) {
      x0 = std::min(x0, p.tau);
      x1 = std::max(x1, p.tau);
    }
  if (x0 > x1) {  // no thresholds
    x0 = 0;
    x1 = 1;
  } else if (x0 == x1) {  // one
    x0 -= 1;
    x1 += 1;
  }
  const PlotArea area{x0, x1, 0, 1};
  std::string s = PlotStart(title);
  s += HorizontalGrid(area, 0.25, 4);
  // x ticks at multiples of a nice step inside the thresholds' range
  const double step = NiceStep((x1 - x0) / 6);
  for (double xv = std::ceil(x0 / step - 1e-9) * step; xv <= x1 + 1e-9 * step; xv += step)
    s += fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{:g}</text>\n", area.X(xv),
                     kH - kB + 18, std::abs(xv) < 1e-9 * step ? 0.0 : xv);
  s += AxisLabels(x_label, "fraction of runs with score > τ");
  // Bands (the 95% interval at each threshold), lines, legend.
  for (size_t i = 0; i < curves.size(); ++i) {
    const ProfileCurve& c = curves[i];
    const char* color = MethodColor(c.method);
    std::string band, line;
    for (const ProfilePoint& p : c.points)
      band += fmt::format("{:.1f},{:.1f} ", area.X(p.tau), area.Y(p.fraction.hi));
    for (auto it = c.points.rbegin(); it != c.points.rend(); ++it)
      band += fmt::format("{:.1f},{:.1f} ", area.X(it->tau), area.Y(it->fraction.lo));
    for (const ProfilePoint& p : c.points)
      line += fmt::format("{:.1f},{:.1f} ", area.X(p.tau), area.Y(p.fraction.value));
    s += BandAndLine(band, line, color) + LegendEntry(i, c.method, color);
  }
  s += "</svg>\n";
  return s;
}

std::string TrajectoriesSvg(const std::string& env, const std::string& title,
                            const std::vector<TrajectoryPanel>& panels,
                            const std::string& caption) {
  const MazeFrame frame = FrameFor(env);
  const envs::MazeLayout& maze = *frame.layout;
  // Panels side by side, each about 260 px wide.
  const double cell = 260.0 / maze.cols(), pw = cell * maze.cols(), ph = cell * maze.rows();
  const double gap = 20, top = 56, bottom = 34;
  const int n = std::max<int>(1, panels.size());
  const double W = std::max(gap + n * (pw + gap), 660.0), H = top + ph + bottom;
  std::string s = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0f}\" height=\"{:.0f}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
      "fill=\"white\"/>\n<text x=\"{}\" y=\"20\" font-size=\"14\">{}</text>\n",
      W, H, gap, XmlText(title));
  s += fmt::format("<text x=\"{}\" y=\"{:.0f}\" fill=\"#444\">{}</text>\n", gap, H - 12,
                   !caption.empty() ? XmlText(caption)
                                    : "lines: final evaluation episodes (episode 0 bold); dots: "
                                      "planner targets s̃(t+1) along episode 0; ring: start; "
                                      "star: goal");
  for (int p = 0; p < n; ++p) {
    const double ox = gap + p * (pw + gap), oy = top;
    auto X = [&](double col_f) { return ox + col_f * cell; };
    auto Y = [&](double row_f) { return oy + row_f * cell; };
    // walls, goal
    for (int r = 0; r < maze.rows(); ++r)
      for (int c = 0; c < maze.cols(); ++c)
        if (maze.IsWall({r, c}))
          s += fmt::format(
              "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" "
              "fill=\"#555\"/>\n",
              X(c), Y(r), cell, cell);
    s += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"none\" "
        "stroke=\"#222\"/>\n",
        ox, oy, pw, ph);
    if (!maze.goal_cells().empty()) {
      const envs::Cell g = maze.goal();
      s += fmt::format(
          "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\" font-size=\"{:.0f}\" "
          "fill=\"#e8a000\">★</text>\n",
          X(g.col + 0.5), Y(g.row + 0.5) + 0.3 * cell * 0.6, cell * 0.6);
    }
    if (p >= static_cast<int>(panels.size())) {
      s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\">no trajectories</text>\n", ox, oy - 8);
      continue;
    }
    const TrajectoryPanel& panel = panels[p];
    const char* color = MethodColor(panel.method);
    std::map<int, std::vector<const TrajectoryPoint*>> episodes;
    for (const TrajectoryPoint& t : panel.points) episodes[t.episode].push_back(&t);
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" fill=\"{}\">{}{}</text>\n", ox, oy - 8, color,
                     XmlText(panel.method + panel.note),
                     panel.seed >= 0
                         ? fmt::format(" (seed {}, {} episodes)", panel.seed, episodes.size())
                         : std::string());
    // paths: episode 0 last so it is drawn on top
    for (auto it = episodes.rbegin(); it != episodes.rend(); ++it) {
      auto pts = it->second;
      std::sort(pts.begin(), pts.end(), [](const TrajectoryPoint* a, const TrajectoryPoint* b) {
        return a->step < b->step;
      });
      std::string line;
      for (const TrajectoryPoint* t : pts) {
        const auto [cf, rf] = frame.ToCell(t->x, t->y);
        line += fmt::format("{:.1f},{:.1f} ", X(cf), Y(rf));
      }
      const bool first = it->first == episodes.begin()->first;
      s += fmt::format(
          "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" "
          "stroke-opacity=\"{}\"/>\n",
          line, color, first ? 2.2 : 1.0, first ? 1.0 : 0.45);
      if (!pts.empty()) {
        const auto [cf, rf] = frame.ToCell(pts.front()->x, pts.front()->y);
        s += fmt::format(
            "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"4\" fill=\"white\" stroke=\"{}\" "
            "stroke-width=\"1.5\"/>\n",
            X(cf), Y(rf), color);
      }
      if (first) {  // planner targets, at most about 80 dots
        std::vector<const TrajectoryPoint*> goals;
        for (const TrajectoryPoint* t : pts)
          if (std::isfinite(t->goal_x) && std::isfinite(t->goal_y)) goals.push_back(t);
        const size_t stride = std::max<size_t>(1, goals.size() / 80);
        for (size_t i = 0; i < goals.size(); i += stride) {
          const auto [cf, rf] = frame.ToCell(goals[i]->goal_x, goals[i]->goal_y);
          s += fmt::format(
              "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"2.2\" fill=\"black\" "
              "fill-opacity=\"0.7\"/>\n",
              X(cf), Y(rf));
        }
      }
    }
  }
  s += "</svg>\n";
  return s;
}

}  // namespace afb::reports
