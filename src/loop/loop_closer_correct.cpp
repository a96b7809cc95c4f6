// Loop correction (ORB-SLAM's CorrectLoop + OptimizeEssentialGraph, on our map).
//
// Notation: S_k = k_from_world as a similarity. "old" = the poses before the
// closure; "init" = the pose-graph start: for the query's connected keyframes
// (itself + covisible) the propagated correction
//   init_n = (old_n old_q^-1) * (q_from_c * old_c),
// for every other keyframe old_k. An edge (i, j) measures i_from_j:
//   - pairs that were related before the loop (spanning tree, covisibility,
//     earlier loops) keep their old relative pose old_i old_j^-1, which for two
//     connected keyframes equals init_i init_j^-1 (same correction on both);
//   - the new loop connections (a connected keyframe and a keyframe it only
//     shares landmarks with after fusion) take init_i init_j^-1.
// The candidate is fixed (gauge). After the solve, a landmark moves with its
// reference keyframe r: p <- S_r_new^-1 (init_r p), and keyframes get the
// rigid pose (R, t / s), as ORB-SLAM does.
#include <algorithm>
#include <chrono>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include "hdpv/core/error.h"
#include "hdpv/loop/loop_closer.h"

namespace hdpv::loop {
namespace {

using geometry::Sim3d;

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

geometry::Rigid3d ToRigidPose(const Sim3d& s) {
  return geometry::Rigid3d(s.rotation.normalized(), s.translation / s.scale);
}

std::pair<KeyframeId, KeyframeId> Ordered(KeyframeId a, KeyframeId b) {
  return a < b ? std::make_pair(a, b) : std::make_pair(b, a);
}

}  // namespace

LoopCorrectionStats CorrectLoop(mapping::Map* map, KeyframeId query, const LoopVerification& loop,
                                const LoopClosingOptions& options) {
  HDPV_CHECK(loop.accepted, "CorrectLoop needs an accepted verification");
  const KeyframeId cand = loop.candidate;
  LoopCorrectionStats stats;

  std::unordered_map<KeyframeId, Sim3d> old_pose, init;
  for (const auto& [id, k] : map->keyframes()) old_pose[id] = Sim3d(k.cam_from_world);
  init = old_pose;

  // 1. Propagate the correction to the query's connected keyframes.
  std::vector<KeyframeId> connected{query};
  std::unordered_map<KeyframeId, std::unordered_set<KeyframeId>> before;  // neighbours before fusion
  for (const auto& [n, w] : map->Covisible(query)) connected.push_back(n);
  const std::unordered_set<KeyframeId> connected_set(connected.begin(), connected.end());
  const Sim3d q_corrected = loop.candidate_from_query.Inverse() * old_pose.at(cand);
  const Sim3d q_old_inv = old_pose.at(query).Inverse();
  for (KeyframeId n : connected) {
    init[n] = (old_pose.at(n) * q_old_inv) * q_corrected;
    for (const auto& [m, w] : map->Covisible(n)) before[n].insert(m);
  }
  stats.connected = static_cast<int>(connected.size());
  stats.correction_m = (init.at(query).Inverse().translation - old_pose.at(query).Inverse().translation).norm();

  // 2. Move their landmarks (reference: the first connected keyframe seeing it).
  std::unordered_map<LandmarkId, KeyframeId> reference;
  for (KeyframeId n : connected) {
    const Sim3d corrected_world_from_n = init.at(n).Inverse();
    const Sim3d& n_old = old_pose.at(n);
    for (LandmarkId l : map->keyframe(n).landmarks) {
      if (!l.Valid() || reference.count(l)) continue;
      mapping::Landmark* lm = map->FindMutableLandmark(l);
      if (lm == nullptr) continue;
      lm->p_in_world = corrected_world_from_n * (n_old * lm->p_in_world);
      reference[l] = n;
    }
  }
  for (KeyframeId n : connected) map->MutableKeyframe(n).cam_from_world = ToRigidPose(init.at(n));

  // 3. Fuse the query's duplicates into the candidate side's landmarks.
  for (const auto& [f, keep] : loop.matches) {
    if (!map->HasLandmark(keep)) continue;
    const LandmarkId own = map->keyframe(query).landmarks[f];
    if (own == keep) continue;
    if (own.Valid() && map->HasLandmark(own)) {
      if (map->landmark(keep).ObservationIn(query) != nullptr) continue;  // both in the query: leave
      map->FuseLandmarks(keep, own);
    } else if (map->landmark(keep).ObservationIn(query) == nullptr) {
      if (own.Valid()) continue;  // slot names a missing landmark: not ours to repair
      map->AddObservation(keep, query, f);
    } else {
      continue;
    }
    map->UpdateDescriptor(keep);
    ++stats.fused;
  }

  // 4. Loop edges on both keyframes.
  auto add_loop_edge = [&](KeyframeId a, KeyframeId b) {
    auto& e = map->MutableKeyframe(a).loop_edges;
    if (std::find(e.begin(), e.end(), b) == e.end()) e.push_back(b);
  };
  add_loop_edge(query, cand);
  add_loop_edge(cand, query);

  // 5. Essential graph.
  const auto tg = std::chrono::steady_clock::now();
  optim::Sim3PoseGraph graph(options.pose_graph.solver);
  std::unordered_map<KeyframeId, int> vertex;
  std::vector<KeyframeId> ids;
  for (const auto& [id, k] : map->keyframes()) {
    vertex[id] = graph.AddVertex(init.at(id), id == cand);
    ids.push_back(id);
  }
  std::set<std::pair<KeyframeId, KeyframeId>> inserted;
  auto add_edge = [&](KeyframeId i, KeyframeId j, bool from_init) {
    if (i == j || !vertex.count(i) || !vertex.count(j)) return;
    if (!inserted.insert(Ordered(i, j)).second) return;
    const auto& src = from_init ? init : old_pose;
    optim::Sim3PoseGraphEdge e;
    e.i = vertex.at(i);
    e.j = vertex.at(j);
    e.i_from_j = src.at(i) * src.at(j).Inverse();
    if (from_init) e.information *= options.pose_graph.new_loop_weight;
    graph.AddEdge(e);
  };
  // New loop connections first, so that the old-pose edges below skip them.
  for (KeyframeId n : connected) {
    for (const auto& [m, w] : map->Covisible(n)) {
      if (connected_set.count(m) || before[n].count(m)) continue;
      add_edge(n, m, true);
    }
  }
  add_edge(query, cand, true);
  for (KeyframeId id : ids) {
    const mapping::Keyframe& k = map->keyframe(id);
    if (k.parent.Valid()) add_edge(id, k.parent, false);
    if (options.pose_graph.use_loop_edges) {
      for (KeyframeId l : k.loop_edges) add_edge(id, l, false);
    }
    if (options.pose_graph.use_covisibility) {
      for (const auto& [m, w] : map->Covisible(id, options.pose_graph.covisibility_min_weight)) {
        if (id < m) add_edge(id, m, false);
      }
    }
  }
  stats.graph_vertices = graph.NumVertices();
  stats.graph_edges = graph.NumEdges();
  const optim::Sim3PoseGraphSummary summary = graph.Solve();
  stats.graph_usable = summary.usable;

  if (summary.usable) {
    // 6. Landmarks follow their reference keyframe; keyframes become rigid.
    for (const auto& [lid, lm_const] : map->landmarks()) {
      KeyframeId r;
      auto it = reference.find(lid);
      if (it != reference.end()) r = it->second;
      else if (!lm_const.observations.empty()) r = lm_const.observations.front().keyframe;
      else if (map->HasKeyframe(lm_const.created_by)) r = lm_const.created_by;
      if (!r.Valid() || !vertex.count(r)) continue;
      const Sim3d updated = graph.Vertex(vertex.at(r));
      map->MutableLandmark(lid).p_in_world = updated.Inverse() * (init.at(r) * lm_const.p_in_world);
    }
    for (KeyframeId id : ids) map->MutableKeyframe(id).cam_from_world = ToRigidPose(graph.Vertex(vertex.at(id)));
  }
  stats.pose_graph_s = Seconds(tg);
  stats.correction_m =
      (map->keyframe(query).CentreInWorld() - old_pose.at(query).Inverse().translation).norm();

  // 7. Bundle adjustment over the loop: the query's window now spans both sides.
  if (options.loop_ba) {
    mapping::LocalBAOptions ba_options = options.ba;
    ba_options.solver.chi2_threshold *= LoopGateScale(*map);
    const mapping::LocalBAStats ba = mapping::RunLocalBundleAdjustment(*map, query, ba_options);
    stats.ba_s = ba.solve_s;
  }
  return stats;
}

}  // namespace hdpv::loop
