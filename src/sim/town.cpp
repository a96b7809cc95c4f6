// Street network, route and the street index. Dressing (buildings, trees...)
// is in dressing.cpp.
#include "hdpv/sim/town.h"

#include <algorithm>
#include <cmath>

#include "hdpv/core/error.h"
#include "hdpv/sim/random.h"

namespace hdpv::sim {

void DressTown(const SimOptions& options, Town* town);  // dressing.cpp

int StreetNetwork::StreetBetween(int a, int b) const {
  for (int s : node_streets[a]) {
    if ((streets[s].a == a && streets[s].b == b) || (streets[s].a == b && streets[s].b == a)) return s;
  }
  return -1;
}

namespace {

void FinishStreet(Street* s) {
  s->arclength.assign(s->points.size(), 0.0);
  for (size_t i = 1; i < s->points.size(); ++i)
    s->arclength[i] = s->arclength[i - 1] + (s->points[i] - s->points[i - 1]).norm();
}

StreetNetwork BuildNetwork(const SimOptions& o, Rng& rng) {
  StreetNetwork n;
  n.grid_x = o.route.grid_x;
  n.grid_y = o.route.grid_y;
  n.road_half_width = o.town.road_half_width_m;
  for (int iy = 0; iy < n.grid_y; ++iy) {
    for (int ix = 0; ix < n.grid_x; ++ix) {
      const double jx = o.town.node_jitter_m * (2 * rng.Uniform() - 1);
      const double jy = o.town.node_jitter_m * (2 * rng.Uniform() - 1);
      n.nodes.emplace_back(ix * o.town.block_x_m + jx, iy * o.town.block_y_m + jy);
    }
  }
  n.node_streets.resize(n.nodes.size());
  auto add = [&](int a, int b) {
    Street s;
    s.a = a;
    s.b = b;
    const Eigen::Vector2d pa = n.nodes[a], pb = n.nodes[b];
    const Eigen::Vector2d d = pb - pa;
    const Eigen::Vector2d normal(-d.y() / d.norm(), d.x() / d.norm());
    double bend = 0;
    if (rng.Bernoulli(o.town.curve_probability)) bend = o.town.curve_offset_m * (2 * rng.Uniform() - 1);
    // Quadratic Bezier through the bent midpoint: control = mid + 2 * bend * n.
    const Eigen::Vector2d ctrl = 0.5 * (pa + pb) + 2.0 * bend * normal;
    const int steps = std::max(2, static_cast<int>(std::ceil(d.norm())));
    for (int i = 0; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      s.points.push_back((1 - t) * (1 - t) * pa + 2 * t * (1 - t) * ctrl + t * t * pb);
    }
    FinishStreet(&s);
    n.node_streets[a].push_back(static_cast<int>(n.streets.size()));
    n.node_streets[b].push_back(static_cast<int>(n.streets.size()));
    n.streets.push_back(std::move(s));
  };
  for (int iy = 0; iy < n.grid_y; ++iy) {
    for (int ix = 0; ix < n.grid_x; ++ix) {
      if (ix + 1 < n.grid_x) add(n.Node(ix, iy), n.Node(ix + 1, iy));
      if (iy + 1 < n.grid_y) add(n.Node(ix, iy), n.Node(ix, iy + 1));
    }
  }
  return n;
}

struct GridPos {
  int x, y;
  bool operator==(const GridPos& o) const { return x == o.x && y == o.y; }
};

// Appends a block loop that starts and ends at the last node of route:
// forward k blocks along d, k to the side l, back, and side-back.
bool AppendLoop(const StreetNetwork& n, GridPos d, GridPos l, int k, std::vector<GridPos>* route) {
  const GridPos p = route->back();
  auto inside = [&](GridPos q) { return q.x >= 0 && q.y >= 0 && q.x < n.grid_x && q.y < n.grid_y; };
  if (!inside({p.x + k * d.x + k * l.x, p.y + k * d.y + k * l.y})) return false;
  if (!inside({p.x + k * d.x, p.y + k * d.y}) || !inside({p.x + k * l.x, p.y + k * l.y})) return false;
  const GridPos legs[4] = {d, l, {-d.x, -d.y}, {-l.x, -l.y}};
  for (const GridPos& g : legs) {
    for (int i = 0; i < k; ++i) route->push_back({route->back().x + g.x, route->back().y + g.y});
  }
  return true;
}

std::vector<GridPos> RoutePattern(const SimOptions& o, const StreetNetwork& n, Rng& rng) {
  const RouteOptions& r = o.route;
  std::vector<GridPos> route;
  if (r.pattern == "sample") {
    // One street, a left-turning block loop back to its start, the same street
    // again (the revisit), then onwards.
    const int y0 = std::min(1, n.grid_y - 2);
    route = {{0, y0}, {1, y0}, {1, y0 + 1}, {0, y0 + 1}, {0, y0}, {1, y0}, {2, y0}, {3, y0}};
  } else if (r.pattern == "lot") {
    route = {{0, 0}, {1, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 0}, {2, 0}, {3, 0}, {3, 1}, {3, 2}, {2, 2}, {1, 2}, {0, 2}};
  } else if (r.pattern == "big_loop") {
    // Counter-clockwise round the grid one block in from its border, with
    // small loops to the inside at evenly spaced corners; then round again.
    const int x0 = 1, y0 = 1, x1 = n.grid_x - 2, y1 = n.grid_y - 2;
    std::vector<GridPos> ring;
    for (int x = x0; x < x1; ++x) ring.push_back({x, y0});
    for (int y = y0; y < y1; ++y) ring.push_back({x1, y});
    for (int x = x1; x > x0; --x) ring.push_back({x, y1});
    for (int y = y1; y > y0; --y) ring.push_back({x0, y});
    const int every = std::max(1, static_cast<int>(ring.size()) / std::max(1, r.loops));
    route.push_back(ring[0]);
    int loops_done = 0;
    for (int lap = 0; lap < 3; ++lap) {
      for (size_t i = 1; i <= ring.size(); ++i) {
        const GridPos cur = route.back();
        const GridPos next = ring[i % ring.size()];
        const GridPos d{next.x - cur.x, next.y - cur.y};
        if (lap == 0 && loops_done < r.loops && static_cast<int>(i) % every == every / 2) {
          if (AppendLoop(n, d, {-d.y, d.x}, 1, &route)) ++loops_done;
        }
        route.push_back(next);
      }
    }
  } else {  // random_loops
    GridPos cur{n.grid_x / 2, n.grid_y / 2};
    GridPos dir{1, 0};
    route.push_back(cur);
    const double block = 0.5 * (o.town.block_x_m + o.town.block_y_m);
    const int total_steps = static_cast<int>(r.length_m / block) + 4;
    const int loop_every = std::max(2, total_steps / (r.loops + 1));
    int steps = 0, next_loop = loop_every;
    const int k = static_cast<int>(r.loop_blocks);
    while (steps < total_steps) {
      if (steps >= next_loop) {
        const GridPos side = rng.Bernoulli(0.5) ? GridPos{-dir.y, dir.x} : GridPos{dir.y, -dir.x};
        const size_t before = route.size();
        const bool first = AppendLoop(n, dir, side, k, &route);
        if (first || AppendLoop(n, dir, {-side.x, -side.y}, k, &route)) {
          // The loop's last leg runs side-back: that is the heading now (the
          // old dir would let the next pick be a U-turn back up that leg).
          dir = first ? GridPos{-side.x, -side.y} : side;
          steps += static_cast<int>(route.size() - before);
          next_loop += loop_every;
          continue;
        }
      }
      // Straight more often than turning; never a U-turn, never off the grid.
      std::vector<std::pair<GridPos, double>> options;
      const GridPos cand[3] = {dir, {-dir.y, dir.x}, {dir.y, -dir.x}};
      const double weight[3] = {0.5, 0.25, 0.25};
      for (int c = 0; c < 3; ++c) {
        const GridPos q{cur.x + cand[c].x, cur.y + cand[c].y};
        if (q.x >= 0 && q.y >= 0 && q.x < n.grid_x && q.y < n.grid_y) options.push_back({cand[c], weight[c]});
      }
      if (options.empty()) options.push_back({{-dir.x, -dir.y}, 1.0});
      double total = 0;
      for (auto& op : options) total += op.second;
      double pick = rng.Uniform() * total;
      GridPos chosen = options.back().first;
      for (auto& op : options) {
        if ((pick -= op.second) < 0) {
          chosen = op.first;
          break;
        }
      }
      dir = chosen;
      cur = {cur.x + dir.x, cur.y + dir.y};
      route.push_back(cur);
      ++steps;
    }
  }
  for (const GridPos& g : route) {
    HDPV_CHECK(g.x >= 0 && g.y >= 0 && g.x < n.grid_x && g.y < n.grid_y,
               "route leaves the grid; route.grid_x/grid_y too small for pattern " << r.pattern);
  }
  return route;
}

}  // namespace

StreetIndex::StreetIndex(const StreetNetwork& network) {
  Eigen::AlignedBox2d box;
  for (const auto& p : network.nodes) box.extend(p);
  for (const auto& s : network.streets)
    for (const auto& p : s.points) box.extend(p);
  origin_ = box.min() - Eigen::Vector2d(kFar + cell_, kFar + cell_);
  nx_ = static_cast<int>((box.max().x() - origin_.x() + kFar) / cell_) + 2;
  ny_ = static_cast<int>((box.max().y() - origin_.y() + kFar) / cell_) + 2;
  nodes_ = network.nodes;
  for (size_t si = 0; si < network.streets.size(); ++si) {
    const Street& s = network.streets[si];
    for (size_t i = 0; i + 1 < s.points.size(); ++i)
      segments_.push_back({s.points[i], s.points[i + 1], s.arclength[i], static_cast<int>(si)});
  }
  // Coarse buckets (the build's own index), 16 cells of 4 m each side.
  const int coarse = 8;
  const int cnx = nx_ / coarse + 1, cny = ny_ / coarse + 1;
  std::vector<std::vector<int>> cseg(static_cast<size_t>(cnx) * cny), cnode(cseg.size());
  auto bucket = [&](const Eigen::Vector2d& p) {
    const Eigen::Vector2d r = (p - origin_) / (cell_ * coarse);
    return static_cast<size_t>(std::clamp(static_cast<int>(r.y()), 0, cny - 1)) * cnx +
           static_cast<size_t>(std::clamp(static_cast<int>(r.x()), 0, cnx - 1));
  };
  for (size_t i = 0; i < segments_.size(); ++i)
    cseg[bucket(0.5 * (segments_[i].a + segments_[i].b))].push_back(static_cast<int>(i));
  for (size_t i = 0; i < nodes_.size(); ++i) cnode[bucket(nodes_[i])].push_back(static_cast<int>(i));
  const double diag = cell_ * std::sqrt(2.0);
  seg_offsets_.assign(1, 0);
  node_offsets_.assign(1, 0);
  std::vector<std::pair<double, int>> cand;
  for (int y = 0; y < ny_; ++y) {
    for (int x = 0; x < nx_; ++x) {
      const Eigen::Vector2d c = origin_ + cell_ * Eigen::Vector2d(x + 0.5, y + 0.5);
      const int bx = static_cast<int>((c.x() - origin_.x()) / (cell_ * coarse));
      const int by = static_cast<int>((c.y() - origin_.y()) / (cell_ * coarse));
      for (int pass = 0; pass < 2; ++pass) {
        cand.clear();
        double best = 1e300;
        for (int yy = std::max(0, by - 1); yy <= std::min(cny - 1, by + 1); ++yy) {
          for (int xx = std::max(0, bx - 1); xx <= std::min(cnx - 1, bx + 1); ++xx) {
            const size_t b = static_cast<size_t>(yy) * cnx + xx;
            for (int id : pass == 0 ? cseg[b] : cnode[b]) {
              double d;
              if (pass == 0) {
                const Segment& s = segments_[id];
                const Eigen::Vector2d ab = s.b - s.a;
                const double t = std::clamp((c - s.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
                d = (c - (s.a + t * ab)).norm();
              } else {
                d = (c - nodes_[id]).norm();
              }
              best = std::min(best, d);
              cand.push_back({d, id});
            }
          }
        }
        // Any point of the cell is within diag/2 of c: a segment further than
        // best + diag from c can never be the nearest one there.
        std::vector<int>& ids = pass == 0 ? seg_ids_ : node_ids_;
        if (best < kFar + diag) {
          for (const auto& [d, id] : cand)
            if (d <= best + diag) ids.push_back(id);
        }
        (pass == 0 ? seg_offsets_ : node_offsets_).push_back(static_cast<int>(ids.size()));
      }
    }
  }
}

StreetQuery StreetIndex::Query(const Eigen::Vector2d& p) const {
  StreetQuery q;
  const Eigen::Vector2d r = (p - origin_) / cell_;
  const int cx = static_cast<int>(std::floor(r.x())), cy = static_cast<int>(std::floor(r.y()));
  if (cx < 0 || cy < 0 || cx >= nx_ || cy >= ny_) return q;
  const size_t c = static_cast<size_t>(cy) * nx_ + cx;
  double best = 1e300, best_node = 1e300;
  for (int k = seg_offsets_[c]; k < seg_offsets_[c + 1]; ++k) {
    const Segment& s = segments_[seg_ids_[k]];
    const Eigen::Vector2d ab = s.b - s.a;
    const double len2 = ab.squaredNorm();
    const double t = std::clamp((p - s.a).dot(ab) / len2, 0.0, 1.0);
    const Eigen::Vector2d d = p - (s.a + t * ab);
    const double d2 = d.squaredNorm();
    if (d2 < best) {
      best = d2;
      q.street = s.street;
      q.arclength = s.s0 + t * std::sqrt(len2);
      q.side = (ab.x() * d.y() - ab.y() * d.x()) >= 0 ? 1.0 : -1.0;
    }
  }
  for (int k = node_offsets_[c]; k < node_offsets_[c + 1]; ++k)
    best_node = std::min(best_node, (p - nodes_[node_ids_[k]]).squaredNorm());
  if (best < 1e299) q.distance = std::sqrt(best);
  if (best_node < 1e299) q.node_distance = std::sqrt(best_node);
  return q;
}

Town BuildTown(const SimOptions& options) {
  Rng rng(Hash(options.seed, 0x70776e));
  Town town;
  town.network = BuildNetwork(options, rng);
  const StreetNetwork& n = town.network;
  const std::vector<GridPos> grid_route = RoutePattern(options, n, rng);
  for (const GridPos& g : grid_route) town.route_nodes.push_back(n.Node(g.x, g.y));

  // Centre line of the route, resampled every 0.5 m, cut at the route length.
  std::vector<Eigen::Vector2d> dense;
  std::vector<double> node_s;
  double s_acc = 0;
  dense.push_back(n.nodes[town.route_nodes[0]]);
  node_s.push_back(0);
  for (size_t i = 0; i + 1 < town.route_nodes.size(); ++i) {
    const int a = town.route_nodes[i], b = town.route_nodes[i + 1];
    const int sid = n.StreetBetween(a, b);
    HDPV_CHECK(sid >= 0, "route nodes " << a << " and " << b << " are not adjacent");
    std::vector<Eigen::Vector2d> pts = n.streets[sid].points;
    if (n.streets[sid].a != a) std::reverse(pts.begin(), pts.end());
    for (size_t k = 1; k < pts.size(); ++k) {
      s_acc += (pts[k] - dense.back()).norm();
      dense.push_back(pts[k]);
    }
    node_s.push_back(s_acc);
  }
  HDPV_INPUT_CHECK(s_acc >= options.route.length_m,
                   "route.length_m = " << options.route.length_m << " is longer than the route pattern '"
                                       << options.route.pattern << "' allows (" << s_acc
                                       << " m); use a larger grid or a shorter length");
  const double step = 0.5;
  const double length = options.route.length_m;
  size_t seg = 0;
  double seg_s0 = 0;
  for (double s = 0; s <= length + 1e-9; s += step) {
    while (seg + 1 < dense.size() - 1 && seg_s0 + (dense[seg + 1] - dense[seg]).norm() < s) {
      seg_s0 += (dense[seg + 1] - dense[seg]).norm();
      ++seg;
    }
    const double len = (dense[seg + 1] - dense[seg]).norm();
    const double t = std::clamp((s - seg_s0) / len, 0.0, 1.0);
    town.route_centre.push_back(dense[seg] + t * (dense[seg + 1] - dense[seg]));
  }
  for (size_t i = 0; i < node_s.size() && node_s[i] <= length; ++i) town.route_node_arclength.push_back(node_s[i]);
  town.route_nodes.resize(town.route_node_arclength.size() + 1 <= town.route_nodes.size()
                              ? town.route_node_arclength.size() + 1
                              : town.route_nodes.size());
  town.index = StreetIndex(town.network);
  DressTown(options, &town);
  return town;
}

}  // namespace hdpv::sim
