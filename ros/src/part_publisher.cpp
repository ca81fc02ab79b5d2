#include "vfix/ros/part_publisher.hpp"

#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <vfix_msgs/PartSet.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "conversions.hpp"

namespace vfix::ros_bridge {
namespace {

std_msgs::ColorRGBA rgba(float r, float g, float b, float a) {
  std_msgs::ColorRGBA c;
  c.r = r, c.g = g, c.b = b, c.a = a;
  return c;
}

std_msgs::ColorRGBA colour_of(const std::string& class_name, const perception::DetectorConfig& config) {
  if (class_name == config.fixture_class) return rgba(0.1f, 0.3f, 1.0f, 0.9f);
  if (class_name == config.bolt_class) return rgba(0.1f, 0.9f, 0.2f, 0.9f);
  return rgba(0.9f, 0.6f, 0.1f, 0.9f);
}

geometry_msgs::Pose to_pose(const Eigen::Isometry3d& T) {
  const geometry_msgs::Transform t = to_transform(T);
  geometry_msgs::Pose p;
  p.position.x = t.translation.x;
  p.position.y = t.translation.y;
  p.position.z = t.translation.z;
  p.orientation = t.rotation;
  return p;
}

geometry_msgs::Point point(const Eigen::Vector3d& p) {
  geometry_msgs::Point q;
  q.x = p.x(), q.y = p.y(), q.z = p.z();
  return q;
}

// One phase's drawing: the reach of every fixture with a role, and the force slice.
void add_fields(const constraints::FixtureSet& fixtures, const constraints::TaskState& state, const std::string& phase,
                const FieldDrawing& d, const std_msgs::Header& header, int* reach_drawn,
                visualization_msgs::MarkerArray* out) {
  visualization_msgs::Marker reach;
  reach.header = header;
  reach.ns = phase + "/reach";
  reach.id = 0;
  reach.type = visualization_msgs::Marker::SPHERE;  // one per fixture: the reach differs per class
  reach.action = visualization_msgs::Marker::ADD;
  reach.pose.orientation.w = 1.0;
  int id = 0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const constraints::Fixture& f : fixtures.fixtures()) {
    lo = lo.cwiseMin(f.p_base);
    hi = hi.cwiseMax(f.p_base);
    const constraints::Role role = f.role(state);
    if (role == constraints::Role::kNone) continue;
    visualization_msgs::Marker m = reach;
    m.id = id++;
    m.pose.position = point(f.p_base);
    m.scale.x = m.scale.y = m.scale.z = 2 * f.profile.range_m;
    m.color = role == constraints::Role::kAttract ? rgba(0.1f, 0.9f, 0.2f, 0.12f) : rgba(1.0f, 0.15f, 0.1f, 0.12f);
    out->markers.push_back(m);
  }
  // The spheres of an earlier, larger set that this one no longer has.
  visualization_msgs::Marker clear = reach;
  clear.action = visualization_msgs::Marker::DELETE;
  for (int k = id; k < *reach_drawn; ++k) {
    clear.id = k;
    out->markers.push_back(clear);
  }
  *reach_drawn = id;

  visualization_msgs::Marker force;
  force.header = header;
  force.ns = phase + "/force";
  force.id = 0;
  force.type = visualization_msgs::Marker::LINE_LIST;
  force.action = visualization_msgs::Marker::ADD;
  force.pose.orientation.w = 1.0;
  force.scale.x = 0.0015;  // line width [m]
  if (!fixtures.fixtures().empty()) {
    const double z = hi.z() + d.slice_above_parts_m, saturation = fixtures.saturation_N();
    const int nx = static_cast<int>(std::floor((hi.x() - lo.x() + 2 * d.margin_m) / d.grid_step_m)) + 1;
    const int ny = static_cast<int>(std::floor((hi.y() - lo.y() + 2 * d.margin_m) / d.grid_step_m)) + 1;
    for (int i = 0; i < std::min(nx, 200); ++i) {
      for (int j = 0; j < std::min(ny, 200); ++j) {
        const Eigen::Vector3d p(lo.x() - d.margin_m + i * d.grid_step_m, lo.y() - d.margin_m + j * d.grid_step_m, z);
        const Eigen::Vector3d F = fixtures.force(p, state);
        const double n = F.norm();
        if (!(n > 0.02 * saturation)) continue;
        const float share = static_cast<float>(std::min(1.0, n / saturation));
        const std_msgs::ColorRGBA c = rgba(1.0f, 1.0f - share, 0.0f, 0.9f);
        force.points.push_back(point(p));
        force.points.push_back(point(p + d.length_per_N_m * F));
        force.colors.push_back(c);
        force.colors.push_back(c);
      }
    }
  }
  // RViz refuses an empty LINE_LIST: no force anywhere is said with a DELETE.
  if (force.points.empty()) force.action = visualization_msgs::Marker::DELETE;
  out->markers.push_back(force);
}

}  // namespace

struct PartPublisher::Impl {
  std::string base_frame;
  perception::DetectorConfig detector;
  FieldDrawing fields;
  ::ros::NodeHandle nh;
  ::ros::Publisher parts, markers, field_markers, cloud;
  std::map<std::string, std::string> mesh_resource;
  std::map<int, std::string> shown;       // track id -> marker namespace, drawn last time
  int reach_free = 0, reach_holding = 0;  // reach spheres drawn last time, per phase
};

PartPublisher::PartPublisher(const std::string& base_frame, const perception::DetectorConfig& detector,
                             FieldDrawing fields)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.base_frame = base_frame;
  s.detector = detector;
  s.fields = fields;
  s.parts = s.nh.advertise<vfix_msgs::PartSet>("/vfix/parts", 4);
  s.markers = s.nh.advertise<visualization_msgs::MarkerArray>("/vfix/markers", 4);
  s.field_markers = s.nh.advertise<visualization_msgs::MarkerArray>("/vfix/fields", 2);
  for (const auto& [class_name, model] : detector.cad_models)
    s.mesh_resource[class_name] = "file://" + std::filesystem::absolute(model.file).string();
}

PartPublisher::~PartPublisher() = default;

void PartPublisher::publish(std::int64_t stamp_ns, const constraints::PartSet& parts,
                            const constraints::FixtureSet* fixtures) {
  Impl& s = *impl_;
  std_msgs::Header header;
  header.stamp.fromNSec(static_cast<std::uint64_t>(stamp_ns));
  header.frame_id = s.base_frame;
  vfix_msgs::PartSet out;
  out.header = header;
  for (int k = 0; k < 4; ++k) out.table_plane[static_cast<std::size_t>(k)] = parts.table_plane_base[k];
  visualization_msgs::MarkerArray markers;
  std::map<int, std::string> drawn;
  for (const constraints::Part& p : parts.parts) {
    vfix_msgs::Part part;
    part.track_id = p.track_id;
    part.class_name = p.class_name;
    part.position = point(p.p_base);
    part.has_pose = p.T_base_part.has_value();
    if (p.T_base_part) part.pose = to_pose(*p.T_base_part);
    part.pose.orientation.w = part.has_pose ? part.pose.orientation.w : 1.0;
    if (const auto it = s.mesh_resource.find(p.class_name); it != s.mesh_resource.end())
      part.mesh_resource = it->second;
    out.parts.push_back(part);

    visualization_msgs::Marker marker;
    marker.header = header;
    marker.ns = p.class_name;
    marker.id = p.track_id;
    marker.action = visualization_msgs::Marker::ADD;
    marker.color = colour_of(p.class_name, s.detector);
    marker.pose.orientation.w = 1.0;
    if (!part.mesh_resource.empty() && part.has_pose) {
      marker.type = visualization_msgs::Marker::MESH_RESOURCE;
      marker.mesh_resource = part.mesh_resource;
      marker.pose = part.pose;
      marker.scale.x = marker.scale.y = marker.scale.z = 1.0;
    } else {
      // The reference point: a bolt's top centre, the fixture's hole.
      marker.type = visualization_msgs::Marker::SPHERE;
      marker.pose.position = part.position;
      marker.scale.x = marker.scale.y = marker.scale.z = p.class_name == s.detector.fixture_class ? 0.02 : 0.012;
    }
    markers.markers.push_back(marker);
    drawn[p.track_id] = p.class_name;
  }
  for (const auto& [id, ns] : s.shown) {
    if (const auto it = drawn.find(id); it != drawn.end() && it->second == ns) continue;
    visualization_msgs::Marker gone;
    gone.header = header;
    gone.ns = ns;
    gone.id = id;
    gone.action = visualization_msgs::Marker::DELETE;
    markers.markers.push_back(gone);
  }
  s.shown = drawn;
  s.parts.publish(out);
  if (!markers.markers.empty()) s.markers.publish(markers);  // nothing to add or delete: nothing to say
  if (fixtures && s.field_markers.getNumSubscribers() > 0) {
    visualization_msgs::MarkerArray fields;
    add_fields(*fixtures, constraints::TaskState::free(), "free", s.fields, header, &s.reach_free, &fields);
    add_fields(*fixtures, constraints::TaskState::holding_unseen(), "holding", s.fields, header, &s.reach_holding,
               &fields);
    s.field_markers.publish(fields);
  }
}

void PartPublisher::publish_cloud(std::int64_t stamp_ns, const std::vector<Eigen::Vector3f>& points_base) {
  Impl& s = *impl_;
  if (!s.cloud) s.cloud = s.nh.advertise<sensor_msgs::PointCloud2>("/vfix/cloud", 2);
  if (s.cloud.getNumSubscribers() == 0) return;
  sensor_msgs::PointCloud2 cloud;
  cloud.header.stamp.fromNSec(static_cast<std::uint64_t>(stamp_ns));
  cloud.header.frame_id = s.base_frame;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2FieldsByString(1, "xyz");
  modifier.resize(points_base.size());
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  for (const Eigen::Vector3f& p : points_base) {
    *x = p.x(), *y = p.y(), *z = p.z();
    ++x, ++y, ++z;
  }
  s.cloud.publish(cloud);
}

}  // namespace vfix::ros_bridge
