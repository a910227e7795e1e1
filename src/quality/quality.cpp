// SPDX-License-Identifier: AGPL-3.0-or-later
#include "quality/quality.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/vec3.h"

namespace seistet::quality {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr double kDegreesPerRadian = 180 / 3.14159265358979323846;
// Inradius over edge length of the regular tet, exactly 1/sqrt(24) (~0.2041 in the design notes).
const double kRegularInradiusPerEdge = 1.0 / std::sqrt(24.0);

// Running min / sum / max; the mean is taken at the end so the pass needs no storage.
class Accumulator {
 public:
  void add(double value) {
    min_ = std::min(min_, value);
    max_ = std::max(max_, value);
    sum_ += value;
    ++count_;
  }
  MinMeanMax result() const {
    if (count_ == 0) return {};
    return {min_, sum_ / static_cast<double>(count_), max_};
  }

 private:
  double min_ = kInfinity, max_ = -kInfinity, sum_ = 0;
  std::uint64_t count_ = 0;
};

// Nearest-rank percentile index (1-based rank ceil(percent/100 * n)) in a sorted array of n > 0.
std::size_t nearest_rank_index(std::size_t n, std::size_t percent) {
  const std::size_t rank = (percent * n + 99) / 100;
  return std::max<std::size_t>(rank, 1) - 1;
}

void check_per_tet_size(std::size_t size, std::size_t tets, const char* name) {
  if (size != 0 && size != tets)
    throw std::invalid_argument(std::string("TetMesh::") + name + " has " + std::to_string(size) +
                                " entries for " + std::to_string(tets) + " tets");
}

bool positive_finite(double value) { return value > 0 && std::isfinite(value); }

std::size_t ratio_bin(double ratio) {
  const double bin = std::floor(std::log2(ratio) * kRatioBinsPerOctave) + kRatioBins / 2;
  return static_cast<std::size_t>(std::clamp(bin, 0.0, kRatioBins - 1.0));
}

/// The geometric centre of a histogram bin.
double ratio_of_bin(std::size_t bin) {
  return std::exp2((static_cast<double>(bin) - kRatioBins / 2 + 0.5) / kRatioBinsPerOctave);
}

double cfl_efficiency(double min_inradius_over_velocity, double min_target_over_velocity) {
  if (!(std::isfinite(min_target_over_velocity) && min_target_over_velocity > 0)) return 0;
  return min_inradius_over_velocity / (kRegularInradiusPerEdge * min_target_over_velocity);
}

std::string format(const char* pattern, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* pattern, ...) {
  char buffer[512];
  va_list args;
  va_start(args, pattern);
  std::vsnprintf(buffer, sizeof buffer, pattern, args);
  va_end(args);
  return buffer;
}

nlohmann::ordered_json to_json(const MinMeanMax& values) {
  return {{"min", values.min}, {"mean", values.mean}, {"max", values.max}};
}

}  // namespace

TetShape tet_shape(const std::array<const double*, 4>& p) {
  const Vec3 a = sub(p[1], p[0]), b = sub(p[2], p[0]), c = sub(p[3], p[0]);
  const Vec3 edge12 = sub(p[2], p[1]), edge13 = sub(p[3], p[1]), edge23 = sub(p[3], p[2]);
  const Vec3 bc = cross(b, c), ca = cross(c, a), ab = cross(a, b);
  const double triple = dot(a, bc);  // 6 V

  TetShape shape;
  shape.volume = triple / 6;

  // Face normals of length twice the face area, face k opposite vertex k, outward for positive
  // volume. Only products of pairs matter below, so an inverted tet gives the same angles.
  const std::array<Vec3, 4> face = {cross(edge12, edge13), Vec3{-bc[0], -bc[1], -bc[2]},
                                    Vec3{-ca[0], -ca[1], -ca[2]}, Vec3{-ab[0], -ab[1], -ab[2]}};
  std::array<double, 4> face_norm;
  double area_sum = 0;
  for (int k = 0; k < 4; ++k) {
    face_norm[k] = norm(face[k]);
    area_sum += face_norm[k] / 2;
  }

  // The dihedral angle at the edge shared by faces i and j is pi minus the angle between their
  // outward normals, so its cosine is -n_i.n_j. Only the extreme cosines need an acos.
  double max_cos = -1, min_cos = 1;
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      const double denominator = face_norm[i] * face_norm[j];
      // A zero-area face has no normal: count its angles as 0 (the worst possible).
      const double cosine =
          denominator > 0 ? std::clamp(-dot(face[i], face[j]) / denominator, -1.0, 1.0) : 1.0;
      max_cos = std::max(max_cos, cosine);
      min_cos = std::min(min_cos, cosine);
    }
  }
  shape.min_dihedral = std::acos(max_cos) * kDegreesPerRadian;
  shape.max_dihedral = std::acos(min_cos) * kDegreesPerRadian;

  const double abs_volume = std::abs(shape.volume);
  shape.inradius = area_sum > 0 ? 3 * abs_volume / area_sum : 0;

  // Circumcentre relative to p0: (|a|^2 b x c + |b|^2 c x a + |c|^2 a x b) / (2 a.(b x c)).
  if (triple != 0) {
    const double aa = dot(a, a), bb = dot(b, b), cc = dot(c, c);
    const Vec3 centre = {(aa * bc[0] + bb * ca[0] + cc * ab[0]) / (2 * triple),
                         (aa * bc[1] + bb * ca[1] + cc * ab[1]) / (2 * triple),
                         (aa * bc[2] + bb * ca[2] + cc * ab[2]) / (2 * triple)};
    shape.circumradius = norm(centre);
  } else {
    shape.circumradius = kInfinity;
  }

  if (shape.inradius > 0 && std::isfinite(shape.circumradius)) {
    shape.radius_ratio = 3 * shape.inradius / shape.circumradius;
    shape.aspect_ratio = shape.circumradius / (3 * shape.inradius);
  } else {
    shape.radius_ratio = 0;
    shape.aspect_ratio = kInfinity;
  }

  shape.mean_edge = (norm(a) + norm(b) + norm(c) + norm(edge12) + norm(edge13) + norm(edge23)) / 6;
  return shape;
}

QualityReport assess(const TetMesh& mesh) {
  const std::size_t tet_count = mesh.tet_count();
  const std::size_t vertex_count = mesh.vertex_count();
  check_per_tet_size(mesh.region.size(), tet_count, "region");
  check_per_tet_size(mesh.velocity.size(), tet_count, "velocity");
  check_per_tet_size(mesh.target_size.size(), tet_count, "target_size");
  const bool has_region = !mesh.region.empty();
  const bool has_velocity = !mesh.velocity.empty();
  const bool has_target = !mesh.target_size.empty();

  QualityReport report;
  report.tets = tet_count;
  report.vertices = vertex_count;

  std::map<std::int32_t, std::uint64_t> region_counts;
  // Meshes come region by region, so the previous region's counter is almost always the one.
  auto last_region = region_counts.end();

  Accumulator dihedral_min, aspect, radius;
  double largest_dihedral = 0;
  std::size_t worst_tet = 0;
  double worst_dihedral = kInfinity;

  std::vector<double> size_ratios;
  if (has_target) size_ratios.reserve(tet_count);
  report.size_ratio_histogram.assign(kRatioBins, 0);

  double min_inradius_over_velocity = kInfinity, min_target_over_velocity = kInfinity;

  for (std::size_t t = 0; t < tet_count; ++t) {
    std::array<const double*, 4> corners;
    for (int k = 0; k < 4; ++k) {
      const std::uint64_t vertex = mesh.tets[4 * t + k];
      if (vertex >= vertex_count)
        throw std::invalid_argument("tet " + std::to_string(t) + " uses vertex " +
                                    std::to_string(vertex) + " of " + std::to_string(vertex_count));
      corners[k] = &mesh.coords[3 * vertex];
    }
    const TetShape shape = tet_shape(corners);

    if (has_region) {
      const std::int32_t region = mesh.region[t];
      if (last_region == region_counts.end() || last_region->first != region)
        last_region = region_counts.try_emplace(region, 0).first;
      ++last_region->second;
    }

    report.volume += shape.volume;
    if (shape.volume <= 0) ++report.inverted_tets;
    if (shape.min_dihedral < kSliverDihedralDegrees) ++report.sliver_tets;
    dihedral_min.add(shape.min_dihedral);
    largest_dihedral = std::max(largest_dihedral, shape.max_dihedral);
    if (shape.min_dihedral < worst_dihedral) {
      worst_dihedral = shape.min_dihedral;
      worst_tet = t;
    }
    aspect.add(shape.aspect_ratio);
    radius.add(shape.radius_ratio);

    if (!has_target) continue;
    const double target = mesh.target_size[t];
    if (!positive_finite(target)) continue;
    size_ratios.push_back(shape.mean_edge / target);
    ++report.size_ratio_histogram[ratio_bin(size_ratios.back())];
    if (!has_velocity) continue;
    const double velocity = mesh.velocity[t];
    if (!positive_finite(velocity)) continue;
    min_inradius_over_velocity = std::min(min_inradius_over_velocity, shape.inradius / velocity);
    min_target_over_velocity = std::min(min_target_over_velocity, target / velocity);
  }

  report.tets_per_region.assign(region_counts.begin(), region_counts.end());
  report.dihedral = dihedral_min.result();
  report.dihedral.max = largest_dihedral;
  report.aspect_ratio = aspect.result();
  report.radius_ratio = radius.result();

  if (!size_ratios.empty()) {
    const auto [min_ratio, max_ratio] = std::minmax_element(size_ratios.begin(), size_ratios.end());
    report.size_ratio_min = *min_ratio;
    report.size_ratio_max = *max_ratio;
    // Select the median first, then the outer percentiles within the two halves it leaves.
    const std::size_t n = size_ratios.size();
    const std::size_t i01 = nearest_rank_index(n, 1), i50 = nearest_rank_index(n, 50),
                      i99 = nearest_rank_index(n, 99);
    const auto begin = size_ratios.begin();
    std::nth_element(begin, begin + i50, size_ratios.end());
    report.size_ratio_p50 = size_ratios[i50];
    if (i01 < i50) std::nth_element(begin, begin + i01, begin + i50);
    report.size_ratio_p01 = size_ratios[i01];
    if (i99 > i50) std::nth_element(begin + i50 + 1, begin + i99, size_ratios.end());
    report.size_ratio_p99 = size_ratios[i99];
  }

  report.min_inradius_over_velocity = min_inradius_over_velocity;
  report.min_target_over_velocity = min_target_over_velocity;
  report.cfl_efficiency = cfl_efficiency(min_inradius_over_velocity, min_target_over_velocity);

  if (tet_count > 0) {
    for (int axis = 0; axis < 3; ++axis) {
      double sum = 0;
      for (int k = 0; k < 4; ++k) sum += mesh.coords[3 * mesh.tets[4 * worst_tet + k] + axis];
      report.worst_dihedral_at[axis] = sum / 4 + mesh.origin[axis];
    }
  }
  return report;
}

QualityReport combine(const std::vector<QualityReport>& parts) {
  QualityReport out;
  out.size_ratio_histogram.assign(kRatioBins, 0);
  out.min_inradius_over_velocity = out.min_target_over_velocity = kInfinity;
  out.size_ratio_min = kInfinity;
  out.size_ratio_max = -kInfinity;
  std::map<std::int32_t, std::uint64_t> region_counts;
  double dihedral_sum = 0, aspect_sum = 0, radius_sum = 0;
  MinMeanMax dihedral{kInfinity, 0, 0}, aspect{kInfinity, 0, 0}, radius{kInfinity, 0, 0};
  for (const QualityReport& p : parts) {
    if (p.tets == 0) continue;
    out.tets += p.tets;
    out.vertices += p.vertices;
    for (const auto& [region, tets] : p.tets_per_region) region_counts[region] += tets;
    out.volume += p.volume;
    out.inverted_tets += p.inverted_tets;
    out.sliver_tets += p.sliver_tets;
    const auto n = static_cast<double>(p.tets);
    dihedral_sum += p.dihedral.mean * n;
    aspect_sum += p.aspect_ratio.mean * n;
    radius_sum += p.radius_ratio.mean * n;
    if (p.dihedral.min < dihedral.min) out.worst_dihedral_at = p.worst_dihedral_at;
    dihedral = {std::min(dihedral.min, p.dihedral.min), 0, std::max(dihedral.max, p.dihedral.max)};
    aspect = {std::min(aspect.min, p.aspect_ratio.min), 0,
              std::max(aspect.max, p.aspect_ratio.max)};
    radius = {std::min(radius.min, p.radius_ratio.min), 0,
              std::max(radius.max, p.radius_ratio.max)};
    std::uint64_t part_ratios = 0;
    for (std::size_t b = 0;
         b < p.size_ratio_histogram.size() && b < out.size_ratio_histogram.size(); ++b) {
      out.size_ratio_histogram[b] += p.size_ratio_histogram[b];
      part_ratios += p.size_ratio_histogram[b];
    }
    if (part_ratios > 0) {
      out.size_ratio_min = std::min(out.size_ratio_min, p.size_ratio_min);
      out.size_ratio_max = std::max(out.size_ratio_max, p.size_ratio_max);
    }
    out.min_inradius_over_velocity =
        std::min(out.min_inradius_over_velocity, p.min_inradius_over_velocity);
    out.min_target_over_velocity =
        std::min(out.min_target_over_velocity, p.min_target_over_velocity);
  }
  if (out.tets == 0) return QualityReport{};
  const auto n = static_cast<double>(out.tets);
  out.tets_per_region.assign(region_counts.begin(), region_counts.end());
  out.dihedral = {dihedral.min, dihedral_sum / n, dihedral.max};
  out.aspect_ratio = {aspect.min, aspect_sum / n, aspect.max};
  out.radius_ratio = {radius.min, radius_sum / n, radius.max};
  out.cfl_efficiency = cfl_efficiency(out.min_inradius_over_velocity, out.min_target_over_velocity);

  std::uint64_t ratios = 0;
  for (const auto c : out.size_ratio_histogram) ratios += c;
  if (ratios == 0) {
    out.size_ratio_min = out.size_ratio_max = 0;
    return out;
  }
  const auto percentile = [&](std::size_t percent) {
    const std::uint64_t rank = nearest_rank_index(ratios, percent) + 1;
    std::uint64_t seen = 0;
    std::size_t bin = 0;
    while ((seen += out.size_ratio_histogram[bin]) < rank) ++bin;
    return std::clamp(ratio_of_bin(bin), out.size_ratio_min, out.size_ratio_max);
  };
  out.size_ratio_p01 = percentile(1);
  out.size_ratio_p50 = percentile(50);
  out.size_ratio_p99 = percentile(99);
  return out;
}

std::string to_json(const QualityReport& report) {
  nlohmann::ordered_json regions = nlohmann::ordered_json::array();
  for (const auto& [region, tets] : report.tets_per_region)
    regions.push_back({{"region", region}, {"tets", tets}});

  const nlohmann::ordered_json json = {
      {"tets", report.tets},
      {"vertices", report.vertices},
      {"tets_per_region", regions},
      {"volume", report.volume},
      {"inverted_tets", report.inverted_tets},
      {"sliver_tets", report.sliver_tets},
      {"sliver_dihedral_threshold_deg", kSliverDihedralDegrees},
      {"dihedral_deg", to_json(report.dihedral)},
      {"aspect_ratio", to_json(report.aspect_ratio)},
      {"radius_ratio", to_json(report.radius_ratio)},
      {"size_ratio",
       {{"min", report.size_ratio_min},
        {"p01", report.size_ratio_p01},
        {"p50", report.size_ratio_p50},
        {"p99", report.size_ratio_p99},
        {"max", report.size_ratio_max}}},
      {"cfl_efficiency", report.cfl_efficiency},
      {"worst_dihedral_at", report.worst_dihedral_at},
  };
  return json.dump(2) + "\n";
}

std::string summary(const QualityReport& report) {
  const auto& at = report.worst_dihedral_at;
  std::string text;
  text += format("tets %llu, vertices %llu, regions %zu, volume %.6g, inverted %llu\n",
                 static_cast<unsigned long long>(report.tets),
                 static_cast<unsigned long long>(report.vertices), report.tets_per_region.size(),
                 report.volume, static_cast<unsigned long long>(report.inverted_tets));
  text += format(
      "dihedral (deg): min %.2f, mean of tet minima %.2f, max %.2f; %llu tets below %g; worst at "
      "(%.6g, %.6g, %.6g)\n",
      report.dihedral.min, report.dihedral.mean, report.dihedral.max,
      static_cast<unsigned long long>(report.sliver_tets), kSliverDihedralDegrees, at[0], at[1],
      at[2]);
  text += format("aspect ratio R/(3r): min %.3f, mean %.3f, max %.3f\n", report.aspect_ratio.min,
                 report.aspect_ratio.mean, report.aspect_ratio.max);
  text += format("radius ratio 3r/R: min %.3f, mean %.3f, max %.3f\n", report.radius_ratio.min,
                 report.radius_ratio.mean, report.radius_ratio.max);
  const bool sized =
      std::any_of(report.size_ratio_histogram.begin(), report.size_ratio_histogram.end(),
                  [](std::uint64_t n) { return n > 0; });
  if (!sized) return text + "size ratio and CFL efficiency: no target sizes in this mesh\n";
  text += format("size ratio edge/target: p01 %.3f, p50 %.3f, p99 %.3f (min %.3f, max %.3f)\n",
                 report.size_ratio_p01, report.size_ratio_p50, report.size_ratio_p99,
                 report.size_ratio_min, report.size_ratio_max);
  text += format("CFL efficiency: %.3f\n", report.cfl_efficiency);
  return text;
}

}  // namespace seistet::quality
