// Loop correction (ORB-SLAM's CorrectLoop + OptimizeEssentialGraph, on our map).
//
// Notation: S_k = k_from_world as a similarity. "old" = the poses before the
// closure; V = old_q^-1 (q_from_c * old_c) the correction as a change of world
// frame (S_q V is where the loop puts the query). "init" = the pose-graph start:
//   init_n = old_n V for the query's connected keyframes (itself + covisible);
//   init_k = old_k Exp(a_k Log V) for the other keyframes made since the
//     candidate, a_k the fraction of the path from the candidate to the query
//     travelled at k (distribute_correction; otherwise old_k);
//   init_k = old_k for the rest.
// An edge (i, j) measures i_from_j:
//   - pairs that were related before the loop (spanning tree, covisibility,
//     earlier loops) keep their old relative pose old_i old_j^-1, which for two
//     connected keyframes equals init_i init_j^-1 (same correction on both);
//   - the new loop connections (a connected keyframe n and a keyframe m it only
//     shares landmarks with after fusion) take init_n old_m^-1.
// The candidate is fixed (gauge); with bound_to_loop only the keyframes since
// the candidate and the connected ones are free, and older keyframes an edge
// reaches are fixed. After the solve, a landmark moves with its reference
// keyframe r: p <- S_r_new^-1 (S_r p), S_r the pose p was last expressed with,
// and keyframes get the rigid pose (R, t / s), as ORB-SLAM does.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <map>
#include <set>
#include <tuple>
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

// Keyframe pairs (older, newer), at least one of them free, that share at
// least min_shared landmarks, in id order. One pass over the landmarks: asking
// Map::Covisible of each free keyframe looked every observation's landmark up
// again (0.52 s against 0.14 s on a 5000-keyframe ring, docs/loop_closing.md).
std::vector<std::pair<KeyframeId, KeyframeId>> StrongCovisiblePairs(
    const mapping::Map& map, const std::unordered_set<KeyframeId>& free_set, int min_shared) {
  std::uint32_t max_id = 0;
  for (KeyframeId id : free_set) max_id = std::max(max_id, id.value);
  std::vector<char> is_free(max_id + 1, 0);
  for (KeyframeId id : free_set) is_free[id.value] = 1;
  auto free_kf = [&](KeyframeId k) { return k.value <= max_id && is_free[k.value]; };
  std::unordered_map<std::uint64_t, int> shared;
  std::vector<KeyframeId> seen;
  for (const auto& [lid, lm] : map.landmarks()) {
    seen.clear();
    bool any_free = false;
    for (const mapping::Observation& o : lm.observations) {
      seen.push_back(o.keyframe);
      any_free = any_free || free_kf(o.keyframe);
    }
    if (!any_free || seen.size() < 2) continue;
    std::sort(seen.begin(), seen.end());
    seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
    for (size_t x = 0; x < seen.size(); ++x) {
      for (size_t y = x + 1; y < seen.size(); ++y) {
        if (!free_kf(seen[x]) && !free_kf(seen[y])) continue;
        ++shared[(std::uint64_t{seen[x].value} << 32) | seen[y].value];
      }
    }
  }
  std::vector<std::pair<KeyframeId, KeyframeId>> out;
  for (const auto& [key, n] : shared) {
    if (n >= min_shared) {
      out.emplace_back(KeyframeId(static_cast<std::uint32_t>(key >> 32)), KeyframeId(static_cast<std::uint32_t>(key)));
    }
  }
  std::sort(out.begin(), out.end());
  return out;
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
  // S_n -> S_n V moves the query onto q_corrected: V is the correction as a
  // change of world frame, applied whole to the query's connected keyframes.
  const Sim3d correction = q_old_inv * q_corrected;
  for (KeyframeId n : connected) {
    init[n] = old_pose.at(n) * correction;
    for (const auto& [m, w] : map->Covisible(n)) before[n].insert(m);
  }
  // The keyframes made since the candidate: the path the drift accumulated on.
  std::vector<KeyframeId> since;
  for (auto it = map->keyframes().upper_bound(cand); it != map->keyframes().end(); ++it) {
    since.push_back(it->first);
  }
  if (loop.merge_at.Valid()) {
    // A merge: the query's segment is off by its start's guess, not by drift
    // along the path, so it starts whole at the correction and the
    // candidate's segment where it is.
    for (const KeyframeId k : since) {
      if (!connected_set.count(k) && !(k < loop.merge_at)) init[k] = old_pose.at(k) * correction;
    }
  } else if (options.pose_graph.distribute_correction && !since.empty()) {
    std::vector<double> path(since.size(), 0.0);
    Eigen::Vector3d prev = map->keyframe(cand).CentreInWorld();
    for (size_t k = 0; k < since.size(); ++k) {
      const Eigen::Vector3d c = map->keyframe(since[k]).CentreInWorld();
      path[k] = (k ? path[k - 1] : 0.0) + (c - prev).norm();
      prev = c;
    }
    const auto query_at = std::find(since.begin(), since.end(), query);
    const double total = query_at == since.end() ? 0.0 : path[query_at - since.begin()];
    const Sim3d::Vec7 xi = correction.Log();
    for (size_t k = 0; k < since.size(); ++k) {
      if (connected_set.count(since[k])) continue;
      const double a = total > 0 ? std::min(1.0, path[k] / total) : 1.0;
      init[since[k]] = old_pose.at(since[k]) * Sim3d::Exp(a * xi);
    }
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

  // 5. Essential graph over the free keyframes; a keyframe outside the free
  // set joins as a fixed vertex where an edge reaches it.
  const auto tg = std::chrono::steady_clock::now();
  std::unordered_set<KeyframeId> free_set;
  if (options.pose_graph.bound_to_loop) {
    free_set.insert(since.begin(), since.end());
    free_set.insert(connected.begin(), connected.end());
  } else {
    for (const auto& [id, k] : map->keyframes()) free_set.insert(id);
  }
  free_set.erase(cand);
  optim::Sim3PoseGraph graph(options.pose_graph.solver);
  std::unordered_map<KeyframeId, int> vertex;
  std::vector<KeyframeId> free_ids;  // in id order
  for (const auto& [id, k] : map->keyframes()) {
    if (free_set.count(id)) free_ids.push_back(id);
  }
  // keep_every: which free keyframes are vertices; a dropped one is
  // represented by the kept one before it (the first free keyframe is kept).
  std::vector<char> kept(free_ids.size(), 1);
  std::unordered_map<KeyframeId, KeyframeId> represented_by;
  if (options.pose_graph.keep_every > 1) {
    for (size_t t = 0; t < free_ids.size(); ++t) {
      const KeyframeId id = free_ids[t];
      // The merged segment's first keyframe and the one before it stay
      // vertices, so that no dropped keyframe is represented by, or blended
      // with, a keyframe on the other side of the break.
      const bool segment_edge = id == loop.merge_at || (t + 1 < free_ids.size() && free_ids[t + 1] == loop.merge_at);
      kept[t] = t % options.pose_graph.keep_every == 0 || t + 1 == free_ids.size() || connected_set.count(id) ||
                !map->keyframe(id).loop_edges.empty() || segment_edge;
    }
    KeyframeId last_kept;
    for (size_t t = 0; t < free_ids.size(); ++t) {
      if (kept[t]) last_kept = free_ids[t];
      else represented_by[free_ids[t]] = last_kept;
    }
  }
  auto rep = [&](KeyframeId id) {
    const auto it = represented_by.find(id);
    return it == represented_by.end() ? id : it->second;
  };
  auto vertex_of = [&](KeyframeId id) {
    auto it = vertex.find(id);
    if (it != vertex.end()) return it->second;
    const bool fixed = !free_set.count(id);
    stats.graph_fixed += fixed ? 1 : 0;
    return vertex[id] = graph.AddVertex(init.at(id), fixed);
  };
  for (size_t t = 0; t < free_ids.size(); ++t) {
    if (kept[t]) vertex_of(free_ids[t]);
  }
  vertex_of(cand);
  std::map<std::pair<KeyframeId, KeyframeId>, size_t> inserted;  // pair -> index in edges
  std::vector<optim::Sim3PoseGraphEdge> edges;
  auto add_edge = [&](KeyframeId i, KeyframeId j, bool from_init, bool older_first = true) {
    if (!map->HasKeyframe(i) || !map->HasKeyframe(j)) return;
    // A dropped keyframe's edge joins its representative, with the
    // representatives' own relative pose; the edges a pair of
    // representatives stands for add their information, so that the
    // coarse chain keeps the stiffness of the edges it replaces.
    const bool collapsed = rep(i) != i || rep(j) != j;
    i = rep(i);
    j = rep(j);
    if (i == j) return;
    if (!free_set.count(i) && !free_set.count(j)) return;
    const auto [at, added] = inserted.emplace(Ordered(i, j), edges.size());
    if (!added) {
      if (collapsed) {
        edges[at->second].information +=
            (from_init ? options.pose_graph.new_loop_weight : 1.0) * optim::Matrix7d::Identity();
      }
      return;
    }
    // A Sim(3) edge's residual is not symmetric under swapping its ends (the
    // translation error is expressed in keyframe i), so the orientation is
    // fixed: covisibility and loop pairs from the older keyframe, spanning-tree
    // edges from the child, as the essential graph has always been built.
    if (!from_init && older_first) std::tie(i, j) = Ordered(i, j);
    // A new loop connection is measured from the loop's correction alone: the
    // connected end corrected, the other where it was (not its spread start).
    auto measured = [&](KeyframeId k) -> const Sim3d& {
      return from_init && connected_set.count(k) ? init.at(k) : old_pose.at(k);
    };
    optim::Sim3PoseGraphEdge e;
    e.i = vertex_of(i);
    e.j = vertex_of(j);
    e.i_from_j = measured(i) * measured(j).Inverse();
    if (from_init) e.information *= options.pose_graph.new_loop_weight;
    edges.push_back(e);
  };
  // New loop connections first, so that the old-pose edges below skip them.
  for (KeyframeId n : connected) {
    for (const auto& [m, w] : map->Covisible(n)) {
      if (connected_set.count(m) || before[n].count(m)) continue;
      add_edge(n, m, true);
    }
  }
  add_edge(query, cand, true);
  // Loop and covisibility edges are symmetric, so the free keyframes' own
  // lists find every one that touches them; then the spanning tree of every
  // keyframe (a parent can be free while its child is not).
  if (options.pose_graph.use_covisibility) {
    for (const auto& [a, b] : StrongCovisiblePairs(*map, free_set, options.pose_graph.covisibility_min_weight)) {
      add_edge(a, b, false);
    }
  }
  if (options.pose_graph.use_loop_edges) {
    for (KeyframeId id : free_ids) {
      for (KeyframeId l : map->keyframe(id).loop_edges) add_edge(id, l, false);
    }
  }
  for (const auto& [id, k] : map->keyframes()) {
    // A segment's first keyframe hangs from the keyframe before the break
    // (Map::AddKeyframe) at the motion model's guess: the merge replaces
    // that guess, so its edge is left out.
    if (id == loop.merge_at && k.parent < id) continue;
    if (k.parent.Valid()) add_edge(id, k.parent, false, false);
  }
  for (const optim::Sim3PoseGraphEdge& e : edges) graph.AddEdge(e);
  stats.graph_vertices = graph.NumVertices();
  stats.graph_edges = graph.NumEdges();
  const optim::Sim3PoseGraphSummary summary = graph.Solve();
  stats.graph_usable = summary.usable;
  stats.graph_iterations = summary.iterations;
  stats.graph_initial_cost = summary.initial_cost;
  stats.graph_final_cost = summary.final_cost;

  if (summary.usable) {
    // The new pose of a free keyframe: its vertex's, or for a dropped one the
    // world correction (old^-1 new) of the kept keyframes before and after
    // it, interpolated by its place between them in id order.
    std::unordered_map<KeyframeId, Sim3d> solved;
    std::vector<Sim3d::Vec7> correction_log(free_ids.size());  // filled at kept indices
    for (size_t t = 0; t < free_ids.size(); ++t) {
      if (!kept[t]) continue;
      const KeyframeId id = free_ids[t];
      solved[id] = graph.Vertex(vertex.at(id));
      if (!represented_by.empty()) correction_log[t] = (old_pose.at(id).Inverse() * solved[id]).Log();
    }
    size_t before_t = 0, after_t = 0;
    for (size_t t = 0; t < free_ids.size(); ++t) {
      if (kept[t]) {
        before_t = t;
        continue;
      }
      after_t = std::max(after_t, t + 1);
      while (!kept[after_t]) ++after_t;  // the last free keyframe is kept
      const double f = static_cast<double>(t - before_t) / static_cast<double>(after_t - before_t);
      solved[free_ids[t]] =
          old_pose.at(free_ids[t]) * Sim3d::Exp((1.0 - f) * correction_log[before_t] + f * correction_log[after_t]);
    }

    // 6. Landmarks follow their reference keyframe; keyframes become rigid.
    for (const auto& [lid, lm_const] : map->landmarks()) {
      // Step 2 moved the connected keyframes' landmarks with their init pose;
      // every other landmark is still where the old poses put it.
      KeyframeId r;
      auto it = reference.find(lid);
      const bool moved = it != reference.end();
      if (moved) r = it->second;
      else if (!lm_const.observations.empty()) r = lm_const.observations.front().keyframe;
      else if (map->HasKeyframe(lm_const.created_by)) r = lm_const.created_by;
      if (!r.Valid() || !free_set.count(r)) continue;
      const Sim3d& updated = solved.at(r);
      const Sim3d& r_from_world = moved ? init.at(r) : old_pose.at(r);
      map->MutableLandmark(lid).p_in_world = updated.Inverse() * (r_from_world * lm_const.p_in_world);
    }
    for (KeyframeId id : free_ids) map->MutableKeyframe(id).cam_from_world = ToRigidPose(solved.at(id));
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
