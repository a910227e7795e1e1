// SPDX-License-Identifier: AGPL-3.0-or-later
#include "quality/pictures.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "quality/quality.h"

namespace seistet::quality {
namespace {

constexpr double kWidth = 900;  // picture width, px, the drawing inside margins
constexpr double kMargin = 50;

/// A colour of the viridis scale at t in [0, 1].
std::string colour(double t) {
  static constexpr std::array<std::array<double, 3>, 5> kStops = {
      {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}}};
  if (!(t >= 0)) t = 0;  // NaN too
  t = std::min(t, 1.0) * (kStops.size() - 1);
  const auto i = std::min<std::size_t>(static_cast<std::size_t>(t), kStops.size() - 2);
  const double f = t - static_cast<double>(i);
  std::array<int, 3> rgb{};
  for (int k = 0; k < 3; ++k) {
    rgb[k] = static_cast<int>(std::lround(kStops[i][k] + f * (kStops[i + 1][k] - kStops[i][k])));
  }
  return fmt::format("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2]);
}

}  // namespace

std::string section_svg(const TetMesh& mesh, int axis, double position, bool z_up) {
  // The section plane's horizontal and vertical axes.
  const int u = axis == 0 ? 1 : 0, v = axis == 2 ? 1 : 2;
  const bool down = v == 2 && !z_up;  // depth grows down the page
  std::vector<std::vector<std::array<double, 2>>> polygons;
  std::vector<float> values;
  std::array<double, 4> box{
      std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
      -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (std::size_t t = 0; t < mesh.tet_count(); ++t) {
    std::array<std::array<double, 3>, 4> p{};
    std::array<double, 4> d{};
    for (int c = 0; c < 4; ++c) {
      for (int k = 0; k < 3; ++k)
        p[c][k] = mesh.coords[3 * mesh.tets[4 * t + c] + k] + mesh.origin[k];
      d[c] = p[c][axis] - position;
    }
    const bool above = std::any_of(d.begin(), d.end(), [](double x) { return x > 0; });
    const bool below = std::any_of(d.begin(), d.end(), [](double x) { return x < 0; });
    if (!above || !below) continue;
    std::vector<std::array<double, 2>> cut;
    for (int a = 0; a < 4; ++a) {
      for (int b = a + 1; b < 4; ++b) {
        if ((d[a] > 0) == (d[b] > 0) || d[a] == d[b]) continue;
        const double s = d[a] / (d[a] - d[b]);
        cut.push_back({p[a][u] + s * (p[b][u] - p[a][u]), p[a][v] + s * (p[b][v] - p[a][v])});
      }
    }
    if (cut.size() < 3) continue;
    double cx = 0, cy = 0;
    for (const auto& q : cut) {
      cx += q[0] / cut.size();
      cy += q[1] / cut.size();
    }
    std::sort(cut.begin(), cut.end(), [&](const auto& a, const auto& b) {
      return std::atan2(a[1] - cy, a[0] - cx) < std::atan2(b[1] - cy, b[0] - cx);
    });
    for (const auto& q : cut) {
      box = {std::min(box[0], q[0]), std::min(box[1], q[1]), std::max(box[2], q[0]),
             std::max(box[3], q[1])};
    }
    polygons.push_back(std::move(cut));
    values.push_back(mesh.velocity.empty() ? 0.0f : mesh.velocity[t]);
  }
  if (polygons.empty()) return "";
  const double span_u = std::max(box[2] - box[0], 1e-9), span_v = std::max(box[3] - box[1], 1e-9);
  const double scale = kWidth / span_u;
  const double height = span_v * scale;
  double vmin = std::numeric_limits<double>::infinity(), vmax = -vmin;
  for (const float value : values) {
    if (!std::isfinite(value)) continue;  // air or a broken file: drawn at the slow end
    vmin = std::min<double>(vmin, value);
    vmax = std::max<double>(vmax, value);
  }
  if (!(vmin <= vmax)) vmin = vmax = 0;
  const auto x_of = [&](double a) { return kMargin + (a - box[0]) * scale; };
  const auto y_of = [&](double b) {
    return kMargin + (down ? (b - box[1]) : (box[3] - b)) * scale;
  };
  const char* names = "xyz";
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0f}\" height=\"{:.0f}\" "
      "font-family=\"sans-serif\" font-size=\"13\">\n"
      "<text x=\"{}\" y=\"20\">section {} = {:g} m: {} tets cut; {} across ({:g} to {:g} m), {} "
      "{} ({:g} to {:g} m)</text>\n<g stroke=\"#222\" stroke-width=\"0.3\">\n",
      kWidth + 2 * kMargin + 120, height + 2 * kMargin, kMargin, names[axis], position,
      polygons.size(), names[u], box[0], box[2], names[v], down ? "down" : "up", box[1], box[3]);
  for (std::size_t i = 0; i < polygons.size(); ++i) {
    std::string points;
    for (const auto& q : polygons[i])
      points += fmt::format("{:.1f},{:.1f} ", x_of(q[0]), y_of(q[1]));
    const std::string fill = mesh.velocity.empty()
                                 ? "#bbbbbb"
                                 : colour(vmax > vmin ? (values[i] - vmin) / (vmax - vmin) : 0.5);
    svg += fmt::format("<polygon points=\"{}\" fill=\"{}\"/>\n", points, fill);
  }
  svg += "</g>\n";
  if (!mesh.velocity.empty()) {
    // The colour scale, slowest at the bottom.
    const double left = kWidth + kMargin + 30;
    for (int k = 0; k < 50; ++k) {
      svg += fmt::format(
          "<rect x=\"{:.0f}\" y=\"{:.1f}\" width=\"20\" height=\"{:.1f}\" fill=\"{}\"/>\n", left,
          kMargin + (49 - k) * height / 50, height / 50 + 0.5, colour(k / 49.0));
    }
    svg += fmt::format("<text x=\"{:.0f}\" y=\"{:.0f}\">{:.0f} m/s</text>\n", left - 5, kMargin - 5,
                       vmax);
    svg += fmt::format("<text x=\"{:.0f}\" y=\"{:.0f}\">{:.0f} m/s</text>\n", left - 5,
                       kMargin + height + 15, vmin);
  }
  return svg + "</svg>\n";
}

std::string dihedral_histogram_svg(const TetMesh& mesh) {
  std::array<std::uint64_t, 90> bins{};
  double smallest = 180;
  for (std::size_t t = 0; t < mesh.tet_count(); ++t) {
    std::array<const double*, 4> p{};
    for (int c = 0; c < 4; ++c) p[c] = &mesh.coords[3 * mesh.tets[4 * t + c]];
    const double angle = tet_shape(p).min_dihedral;
    smallest = std::min(smallest, angle);
    ++bins[std::min<std::size_t>(89, static_cast<std::size_t>(std::max(0.0, angle)))];
  }
  const std::uint64_t most = *std::max_element(bins.begin(), bins.end());
  const double plot_w = 900, plot_h = 300, bar = plot_w / 90;
  const double log_most = std::log10(static_cast<double>(std::max<std::uint64_t>(most, 1)) + 1);
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0f}\" height=\"{:.0f}\" "
      "font-family=\"sans-serif\" font-size=\"13\">\n"
      "<text x=\"{}\" y=\"20\">smallest dihedral angle per tet: {} tets, the smallest {:.2f} "
      "degrees (log count)</text>\n",
      plot_w + 2 * kMargin, plot_h + 2 * kMargin, kMargin, mesh.tet_count(), smallest);
  for (int b = 0; b < 90; ++b) {
    if (bins[b] == 0) continue;
    const double h = plot_h * std::log10(static_cast<double>(bins[b]) + 1) / log_most;
    svg += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" "
        "fill=\"{}\"><title>{}-{} "
        "deg: {}</title></rect>\n",
        kMargin + b * bar, kMargin + plot_h - h, bar - 1, h,
        b < 5    ? "#c0392b"
        : b < 10 ? "#e67e22"
                 : "#2e86c1",
        b, b + 1, bins[b]);
  }
  for (const int mark : {0, 5, 10, 20, 30, 40, 50, 60, 70, 80, 90}) {
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.0f}\" text-anchor=\"middle\">{}</text>\n",
                       kMargin + mark * bar, kMargin + plot_h + 18, mark);
  }
  svg += fmt::format(
      "<line x1=\"{0:.1f}\" x2=\"{0:.1f}\" y1=\"{1}\" y2=\"{2}\" stroke=\"#c0392b\"/>\n",
      kMargin + 5 * bar, kMargin, kMargin + plot_h);
  // The count scale: the tallest bin at the top, 1 at the bottom.
  svg += fmt::format("<text x=\"{:.0f}\" y=\"{:.0f}\" text-anchor=\"end\">{}</text>\n", kMargin - 4,
                     kMargin + 10, most);
  svg += fmt::format("<text x=\"{:.0f}\" y=\"{:.0f}\" text-anchor=\"end\">1</text>\n", kMargin - 4,
                     kMargin + plot_h);
  svg += fmt::format("<text x=\"{:.0f}\" y=\"{:.0f}\" text-anchor=\"middle\">degrees</text>\n",
                     kMargin + plot_w / 2, kMargin + plot_h + 36);
  return svg + "</svg>\n";
}

}  // namespace seistet::quality
