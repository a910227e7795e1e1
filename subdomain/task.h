// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// One subdomain's volume meshing as a self-contained task: everything it needs in, its finished
// tets out. A task runs on any rank or thread and gives the same result; both travel as bytes.

#include <cstdint>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "core/tet_mesh.h"
#include "interfaces/model_window.h"
#include "quality/quality.h"
#include "subdomain/subdomain.h"

namespace seistet::subdomain {

// The face tags and PUML face order (core/tet_mesh.h), as this namespace has always named them.
using seistet::kAbsorbing;
using seistet::kFreeSurface;
using seistet::kInteriorFace;
using seistet::kPumlFaceVertices;

/// The tag of a subdomain boundary face whose other side is `neighbour` (a label or a box face):
/// the top of the box (z min; z is depth) and air are the free surface, the other box faces
/// absorb, faces between labels are interior.
std::uint8_t face_tag(std::int32_t neighbour);

struct SubdomainTask {
  std::uint32_t id = 0;     ///< canonical index of the subdomain
  std::int32_t region = 0;  ///< the model region its tets belong to (input.region is its label)
  SubdomainInput input;
  interfaces::ModelWindow window;  ///< members: the nodes of `region`
};

/// A subdomain's tets. Local vertex numbering as SubdomainMesh: boundary vertex i is global
/// vertex boundary_ids[i], interior vertex j is global vertex (offset of this subdomain) + j.
struct SubdomainResult {
  std::uint32_t id = 0;
  std::int32_t region = 0;
  std::vector<std::uint64_t> boundary_ids;
  std::vector<double> interior_points;  ///< 3 per interior vertex
  std::vector<std::uint32_t> tets;      ///< 4 per tet, positively oriented (exact predicate)
  std::vector<float> velocity;          ///< per tet: model velocity at the centroid
  std::vector<float> vs, rho;           ///< per tet, at the centroid, where the model has them
  std::vector<float> target_size;       ///< per tet: target edge length at the centroid
  std::vector<std::int32_t> boundary;   ///< per tet: face f's tag in bits 8f..8f+7 (PUML "i32")
  quality::QualityReport quality;       ///< of these tets
  double seconds = 0;                   ///< volume meshing and sampling

  std::size_t tet_count() const { return tets.size() / 4; }
  std::size_t interior_count() const { return interior_points.size() / 3; }
};

/// The tets of `mesh` made positively oriented; per-tet data and quality left empty. Throws
/// MeshingError for a flat tet.
SubdomainResult oriented_result(const SubdomainInput& input, SubdomainMesh mesh);

/// Meshes the task (mesh_subdomain sized by the window), orients the tets, and fills velocity,
/// target size, boundary tags and quality.
SubdomainResult run_task(const SubdomainTask& task, const VolumeOptions& options);

std::vector<std::uint8_t> encode(const SubdomainTask& task);
SubdomainTask decode_task(const std::vector<std::uint8_t>& bytes);
std::vector<std::uint8_t> encode(const SubdomainResult& result);
SubdomainResult decode_result(const std::vector<std::uint8_t>& bytes);
std::vector<std::uint8_t> encode(const quality::QualityReport& report);
quality::QualityReport decode_quality(const std::vector<std::uint8_t>& bytes);

/// run_task in mesher processes (the seistet-mesher program, started with posix_spawn on
/// demand, one task at a time each, kept for the next): concurrent calls give the same meshes
/// as serial ones, and a TetGen crash becomes a MeshingError naming the subdomain. Errors of a
/// task are rethrown with their type (InputError, else MeshingError) and message. Thread-safe;
/// the meshers end with the object. The program is $SEISTET_MESHER when set, else
/// seistet-mesher beside the running program, else the one the build made.
class IsolatedMeshers {
 public:
  explicit IsolatedMeshers(const VolumeOptions& options);
  ~IsolatedMeshers();
  IsolatedMeshers(const IsolatedMeshers&) = delete;
  IsolatedMeshers& operator=(const IsolatedMeshers&) = delete;

  /// A task as encode() gives it (as it arrives from another rank).
  SubdomainResult run_encoded(const std::vector<std::uint8_t>& task);
  SubdomainResult run(const SubdomainTask& task) { return run_encoded(encode(task)); }

 private:
  struct Child;
  Child start_child();
  void stop(Child& child, int* status = nullptr);  // closes its pipes and waits for it

  VolumeOptions options_;
  std::string program_;  // the mesher program
  std::mutex mutex_;  // guards idle_
  std::vector<Child> idle_;
};

/// The mesher program's loop: reads VolumeOptions and then encoded tasks from `in`, and answers
/// each on `out` with its encoded result or its error, until `in` closes. Returns the exit code.
int serve_mesher_requests(int in, int out);

/// The id and region at the head of an encoded task. Throws std::runtime_error if it is short.
std::pair<std::uint32_t, std::int32_t> encoded_task_header(const std::vector<std::uint8_t>& bytes);

}  // namespace seistet::subdomain
