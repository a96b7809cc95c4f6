#pragma once
// Moving road users along the driven route (options.traffic): cars in the ego
// vehicle's lane ahead of it and behind it, cars in the opposite lane, and
// pedestrians on both sidewalks. Each agent moves along its line from a hashed
// start arclength at a hashed speed; cars of one lane queue behind slower ones
// and keep clear of the ego vehicle, whose motion is given. The renderer
// intersects the agents' boxes analytically (slab test) at each sensor's own
// time, so images, LiDAR and depth_gt see them at the same places.
#include <Eigen/Core>
#include <cstdint>
#include <iosfwd>
#include <vector>

#include "hdpv/sim/options.h"
#include "hdpv/sim/town.h"
#include "hdpv/sim/trajectory.h"

namespace hdpv::sim {

// A box: its centre, world_from_box rotation (columns: the box's axes in the
// world) and half sizes along those axes.
struct OrientedBox {
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  Eigen::Matrix3f rotation = Eigen::Matrix3f::Identity();
  Eigen::Vector3f half = Eigen::Vector3f::Ones();
};

// Slab test of the ray o + t d against the solid box: the smallest t in
// (0, tmax) where the ray crosses the box's surface (from outside the entry
// face, from inside the exit face) and that face's outward unit normal
// (world). False when there is none.
bool IntersectBox(const OrientedBox& box, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tmax, float* t,
                  Eigen::Vector3f* normal);

// A footprint on the ground: centre, unit forward direction, half sizes.
struct Footprint {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  Eigen::Vector2d forward = Eigen::Vector2d::UnitX();
  double half_length = 0, half_width = 0;
};
// Separating-axis test of two footprints, each grown by its own margins.
bool FootprintsOverlap(const Footprint& a, const Footprint& b);
Footprint Grown(Footprint f, double along, double across);

enum class AgentKind : std::uint8_t { kCar, kPedestrian };
// The line an agent moves along.
enum class AgentLane : std::uint8_t {
  kLeading,        // the ego's driving line, started ahead of the ego
  kFollowing,      // the ego's driving line, entering behind the ego
  kOncoming,       // the opposite lane, driven from the route's end to its start
  kSidewalkRight,  // right of the route (in its direction), either way
  kSidewalkLeft,
};
const char* AgentLaneName(AgentLane lane);

struct Agent {
  int id = 0;
  AgentKind kind = AgentKind::kCar;
  AgentLane lane = AgentLane::kLeading;
  int direction = 1;      // +1 towards increasing arclength of the line, -1 against (pedestrians)
  double speed_mps = 0;   // free speed
  double s0 = 0;          // arclength along the line at t = 0; off the line: enters later or has left
  float length = 0, width = 0, height = 0;  // outer size (m)
  float body_top = 0, cabin_length = 0;     // cars
  Eigen::Vector3f color = Eigen::Vector3f::Ones();   // car paint / pedestrian top
  Eigen::Vector3f color2 = Eigen::Vector3f::Ones();  // pedestrian trousers
  Eigen::Vector3f color3 = Eigen::Vector3f::Ones();  // pedestrian skin
};

// A line sampled at a fixed arclength step, with the ground height under it.
class AgentLine {
 public:
  AgentLine() = default;
  AgentLine(std::vector<Eigen::Vector2d> points, std::vector<float> ground_z, double step);
  double length() const { return points_.size() < 2 ? 0.0 : step_ * static_cast<double>(points_.size() - 1); }
  // Point (z = ground) and unit tangent at arclength s, clamped to the line.
  void At(double s, Eigen::Vector3d* p, Eigen::Vector2d* tangent) const;

 private:
  std::vector<Eigen::Vector2d> points_, tangents_;
  std::vector<float> z_;
  double step_ = 1;
};

enum class AgentMaterial : std::uint8_t { kPaint, kCabin, kTire, kCloth, kSkin };

struct AgentBox {
  OrientedBox box;
  Eigen::Vector3f color = Eigen::Vector3f::Ones();
  AgentMaterial material = AgentMaterial::kPaint;
  int agent = 0;                       // Agent::id
  float glass_lo = 0, glass_hi = 0;    // kCabin: the window band (box-frame z)
};

// Albedo (linear), mirror-like sky reflection weight and LiDAR reflectivity
// of an agent's surface at world point p with unit normal n.
struct AgentShade {
  Eigen::Vector3f albedo = Eigen::Vector3f::Zero();
  float specular = 0;
  float reflectivity = 0.3f;
};
AgentShade ShadeAgent(const AgentBox& box, const Eigen::Vector3f& p, const Eigen::Vector3f& n);

// The agents present at one time near one point, ready for ray casting.
class AgentSet {
 public:
  struct Hit {
    float t = 0;
    Eigen::Vector3f normal = Eigen::Vector3f::Zero();  // outward
    int box = -1;
  };
  void Clear();
  bool empty() const { return bounds_.empty(); }
  size_t agents() const { return bounds_.size(); }
  const AgentBox& box(int i) const { return boxes_[static_cast<size_t>(i)]; }
  // d must be unit. Nearest hit with t in (0, tmax).
  bool Intersect(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tmax, Hit* hit) const;
  bool Occluded(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tmax) const;

 private:
  friend class Traffic;
  struct Bound {
    Eigen::Vector3f centre;
    float radius2;
    int first, count;
  };
  // Whether the ray o + t d can meet the bound's sphere for 0 < t < tmax.
  static bool RayMeetsBound(const Bound& b, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tmax);
  std::vector<Bound> bounds_;
  std::vector<AgentBox> boxes_;
  float top_ = -1e30f;  // highest box top: rays leaving upwards from above it hit nothing
};

class Traffic {
 public:
  static constexpr double kEgoClearanceM = 4.0;  // bumper to bumper along the lane, car to ego vehicle
  static constexpr double kCarClearanceM = 2.5;  // bumper to bumper between cars of one lane
  static constexpr double kCullRadiusM = 120;    // agents further from the sensor are not drawn
  static constexpr double kCheckStepS = 0.1;     // the clearance check samples the drive this often

  static bool Enabled(const TrafficOptions& o) { return o.cars_per_km > 0 || o.pedestrians_per_km > 0; }

  // ego must outlive this. Agents that would come too close to the ego
  // vehicle, or cars to each other across lanes (a route that drives a street
  // twice), at any sample of the drive are left out.
  Traffic(const Town& town, const SimOptions& options, const VehicleTrajectory& ego);

  const std::vector<Agent>& agents() const { return agents_; }
  const AgentLine& line(AgentLane lane) const { return lines_[static_cast<int>(lane)]; }
  int removed() const { return removed_; }

  // Arclength of every agent along its line at time t (indexed by id).
  std::vector<double> ArclengthsAt(double t) const;
  bool Present(int id, double s) const;
  // Where agent id stands at arclength s: ground point and unit facing direction.
  void Place(int id, double s, Eigen::Vector3d* p, Eigen::Vector2d* forward) const;
  Footprint FootprintAt(int id, double s) const;
  // The ego vehicle's body at time t.
  Footprint EgoFootprint(double t) const;
  // Along the ego's line: how far the car's bumper must stay from the ego's
  // IMU point ahead of it (leading) and behind it (following).
  double EgoGapAhead(const Agent& a) const;
  double EgoGapBehind(const Agent& a) const;

  // Replaces out by the agents present at t whose centre lies within radius
  // (m, horizontally) of near.
  void Collect(double t, const Eigen::Vector3d& near, double radius, AgentSet* out) const;

  // traffic.csv: id,kind,lane,direction,speed_mps,start_arclength_m
  void WriteCsv(std::ostream& os) const;

 private:
  void Arclengths(double t, std::vector<double>* s) const;
  void BuildChains();
  // Ids of the agents that break a clearance at some sample of the drive.
  std::vector<int> Conflicts() const;
  // How far agent a at arclength s is from the ego along the route at time t.
  double RouteDistance(const Agent& a, double s, double t) const;

  const VehicleTrajectory* ego_ = nullptr;
  EgoOptions ego_body_;
  AgentLine lines_[5];
  std::vector<Agent> agents_;
  std::vector<int> leading_, following_, oncoming_;  // ids, front first
  int removed_ = 0;
};

}  // namespace hdpv::sim
