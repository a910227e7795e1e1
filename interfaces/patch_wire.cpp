// SPDX-License-Identifier: AGPL-3.0-or-later
// The wire format of patch tasks and results: the bytes a task goes to another rank as (with the
// size window around its patch in place of the size field) and a result comes back as, and the
// checks a decoded buffer must pass. Split from surface_remesh.cpp; no CGAL.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <stdexcept>
#include <vector>

#include "interfaces/surface_remesh.h"

namespace seistet::interfaces {
namespace {

constexpr std::uint32_t kPatchTaskVersion = 5;

}  // namespace

void encode(const PatchTask& task, ByteWriter& out) {
  if (!task.size) throw std::invalid_argument("encode(PatchTask): the task holds no size field");
  // Every point the remesher samples lies in the bounding box of the patch's triangles (not of
  // the curves through it, which may run on beyond a corner); one node more on each side keeps
  // the trilinear cells whole.
  std::array<double, 3> lo, hi;
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  for (std::uint32_t v : task.fine.triangles) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], task.fine.points[3 * v + k]);
      hi[k] = std::max(hi[k], task.fine.points[3 * v + k]);
    }
  }
  const ModelWindow window = extract_size_window(*task.size, lo, hi, 1);
  out.put(kPatchTaskVersion);
  out.put(task.patch);
  out.put(task.sides);
  out.put_vector(task.fine.points);
  out.put_vector(task.fine.triangles);
  out.put<std::uint64_t>(task.network.curves.size());
  for (const auto& chain : task.network.curves) out.put_vector(chain);
  out.put_vector(task.network.on_curve);
  out.put_vector(task.network.edges);
  out.put_vector(task.keep);
  out.put_vector(task.frozen);
  out.put_vector(task.clearance);
  out.put(task.generation);
  out.put_vector(task.fine_vertex);
  out.put(task.box_extent);
  out.put(task.options);
  out.put<std::uint64_t>(task.sibling_curves.size());
  for (const auto& list : task.sibling_curves) out.put_vector(list);
  encode(window, out);
}

PatchTask decode_patch_task(ByteReader& in) {
  if (in.get<std::uint32_t>() != kPatchTaskVersion) {
    throw std::runtime_error("patch task: unknown format version");
  }
  PatchTask task;
  task.patch = in.get<std::uint32_t>();
  task.sides = in.get<SidePair>();
  task.fine.points = in.get_vector<double>();
  task.fine.triangles = in.get_vector<std::uint32_t>();
  task.fine.sides.assign(task.fine.triangles.size() / 3, task.sides);
  const std::size_t vertices = task.fine.points.size() / 3;
  const auto curve_count = in.get<std::uint64_t>();
  if (curve_count > vertices) throw std::runtime_error("patch task: more curves than vertices");
  task.network.curves.resize(curve_count);
  for (auto& chain : task.network.curves) chain = in.get_vector<std::uint32_t>();
  task.network.on_curve = in.get_vector<std::uint8_t>();
  task.network.edges = in.get_vector<std::array<std::uint32_t, 2>>();
  task.keep = in.get_vector<std::uint8_t>();
  task.frozen = in.get_vector<std::uint8_t>();
  task.clearance = in.get_vector<float>();
  task.generation = in.get<std::uint32_t>();
  task.fine_vertex = in.get_vector<std::uint32_t>();
  task.box_extent = in.get<std::array<double, 3>>();
  task.options = in.get<RemeshOptions>();
  const auto sibling_count = in.get<std::uint64_t>();
  if (sibling_count > in.remaining() / sizeof(std::uint64_t))
    throw std::runtime_error("patch task: too many siblings");
  task.sibling_curves.resize(sibling_count);
  for (auto& list : task.sibling_curves) list = in.get_vector<std::uint32_t>();
  task.size_window = decode_model_window(in);
  const auto below = [&](std::uint32_t v) { return v < vertices; };
  bool consistent = task.fine.points.size() % 3 == 0 && task.fine.triangles.size() % 3 == 0 &&
                    task.network.on_curve.size() == vertices && task.keep.size() == vertices &&
                    task.frozen.size() == vertices &&
                    (task.clearance.empty() || task.clearance.size() == vertices) &&
                    std::all_of(task.clearance.begin(), task.clearance.end(),
                                [](float c) { return c >= 0 && std::isfinite(c); }) &&
                    task.fine_vertex.size() == vertices &&
                    std::adjacent_find(task.fine_vertex.begin(), task.fine_vertex.end(),
                                       std::greater_equal<>()) == task.fine_vertex.end() &&
                    std::all_of(task.fine.triangles.begin(), task.fine.triangles.end(), below);
  for (const auto& chain : task.network.curves) {
    consistent = consistent && chain.size() >= 2 && std::all_of(chain.begin(), chain.end(), below);
  }
  for (const auto& edge : task.network.edges) {
    consistent = consistent && below(edge[0]) && below(edge[1]);
  }
  for (const auto& list : task.sibling_curves) {
    consistent = consistent && std::all_of(list.begin(), list.end(), [&](std::uint32_t c) {
                   return c < task.network.curves.size();
                 });
  }
  if (!consistent) throw std::runtime_error("patch task: inconsistent arrays");
  return task;
}

void encode(const PatchResult& result, ByteWriter& out) {
  std::vector<std::uint8_t> is_fine;
  std::vector<std::uint32_t> ids;
  is_fine.reserve(result.corners.size());
  ids.reserve(result.corners.size());
  for (const auto& [fine, id] : result.corners) {
    is_fine.push_back(fine);
    ids.push_back(id);
  }
  out.put_vector(result.points);
  out.put_vector(is_fine);
  out.put_vector(ids);
  out.put_vector(result.failed_curve_vertices);
  out.put(result.seconds);
}

PatchResult decode_patch_result(ByteReader& in) {
  PatchResult result;
  result.points = in.get_vector<double>();
  const auto is_fine = in.get_vector<std::uint8_t>();
  const auto ids = in.get_vector<std::uint32_t>();
  if (is_fine.size() != ids.size()) throw std::runtime_error("patch result: inconsistent arrays");
  result.corners.reserve(ids.size());
  for (std::size_t c = 0; c < ids.size(); ++c) result.corners.emplace_back(is_fine[c] != 0, ids[c]);
  result.failed_curve_vertices = in.get_vector<std::uint32_t>();
  result.seconds = in.get<double>();
  return result;
}

}  // namespace seistet::interfaces
